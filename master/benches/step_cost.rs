//! The master's own cost per FMU per step, on the trivial Dahlquist FMU
//! (`cargo xtask pack` writes `target/fmu/dahlquist.fmu`; the bench skips if it is absent).
//!
//! - `instance_do_step`: the safe wrapper around one fmi2DoStep (the FMU's own cost plus a
//!   status check): the baseline.
//! - `system_1fmu_step_and_record`: one system step plus one recorded row read (one doStep and
//!   one getReal per step, the shape of the figures in FMI-CHECKLIST.md).
//! - `system_2fmu_connected_step`: two instances, x of the first feeding u of the second
//!   (Gauss-Seidel): one getReal, one setReal, two doSteps, one row of two values.
//!
//! - `instance_get_real`: one fmi2GetReal of one value through the wrapper.
//!
//! Master overhead per step, one FMU = system_1fmu - instance_do_step - instance_get_real.
#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use master::instance::{Fmu, Instance, InstanceOptions};
use master::study::Study;
use master::system::{RunOptions, System};
use std::path::PathBuf;
use std::time::Duration;

fn dahlquist() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/dahlquist.fmu");
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("SKIP step_cost: {} not found (run `cargo xtask pack`)", p.display());
        None
    }
}

fn system(fmu: &std::path::Path, two: bool, dir: &std::path::Path) -> System {
    let mut text = format!("[experiment]\nstop = 1e9\nstep = 1e-3\n[fmu.a]\npath = \"{}\"\n", fmu.display());
    if two {
        text.push_str(&format!(
            "[fmu.b]\npath = \"{}\"\n[connections]\n\"a.x\" = \"b.u\"\n[record]\nvariables = [\"a.x\", \"b.x\"]\n",
            fmu.display()
        ));
    } else {
        text.push_str("[record]\nvariables = [\"a.x\"]\n");
    }
    let p = dir.join(if two { "two.toml" } else { "one.toml" });
    std::fs::write(&p, text).unwrap();
    let study = Study::load(&p).unwrap();
    let spec = study.spec(&study.model_descriptions().unwrap(), &[]).unwrap();
    let mut sys = System::new(spec, &RunOptions::default()).unwrap();
    sys.initialize().unwrap();
    sys
}

fn bench(c: &mut Criterion) {
    let Some(fmu_path) = dahlquist() else { return };
    let dir = tempfile::tempdir().unwrap();
    let h = 1e-3;

    let fmu = Fmu::load(&fmu_path).unwrap();
    let mut inst = Instance::new(&fmu, "raw", InstanceOptions::default()).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let mut t = 0.0;
    let mut n = 0u64;
    c.bench_function("instance_do_step", |b| {
        b.iter(|| {
            n += 1;
            let next = n as f64 * h;
            inst.do_step(t, next - t).unwrap();
            t = next;
        })
    });

    let x = fmu.md.variable("x").unwrap().value_reference;
    let mut out = [0.0];
    c.bench_function("instance_get_real", |b| {
        b.iter(|| {
            inst.get_real(&[x], &mut out).unwrap();
            std::hint::black_box(out[0]);
        })
    });

    let mut one = system(&fmu_path, false, dir.path());
    c.bench_function("system_1fmu_step_and_record", |b| {
        b.iter(|| {
            let next = one.time() + h;
            one.step(next - one.time()).unwrap();
            std::hint::black_box(one.sample().unwrap()[0]);
        })
    });

    let mut two = system(&fmu_path, true, dir.path());
    c.bench_function("system_2fmu_connected_step", |b| {
        b.iter(|| {
            let next = two.time() + h;
            two.step(next - two.time()).unwrap();
            std::hint::black_box(two.sample().unwrap()[1]);
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
