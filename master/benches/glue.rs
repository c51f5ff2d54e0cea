//! The FMI 3.0 glue against the FMI 2.0 glue: one communication step of the trivial Dahlquist
//! FMU (one set of its input, one step, one get of its state) through the master's `Instance`,
//! once through the FMI 2.0 archive and once through the FMI 3.0 archive of the same binary
//! (`cargo xtask pack` writes both; the bench skips if one is absent), side by side in one run.
//! The model's own work is the same few flops in both, so the difference is the glue's: the
//! state machine, the reference checks, the FMI 3.0 `nValues` check and `fmi3DoStep`'s outputs.
//! The two run interleaved in every sample (see `bench`), and the ratio is printed.
//! `cargo bench -p master --bench glue`.
#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use master::instance::{Fmu, Instance, InstanceOptions};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn instance(rel: &str) -> Option<(Instance, u32, u32)> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu").join(rel);
    if !p.is_file() {
        eprintln!("SKIP glue: {} not found (run `cargo xtask pack`)", p.display());
        return None;
    }
    let fmu = Fmu::load(&p).unwrap();
    let (u, x) =
        (fmu.md.variable("u").unwrap().value_reference, fmu.md.variable("x").unwrap().value_reference);
    let mut inst = Instance::new(&fmu, "glue", InstanceOptions::default()).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    Some((inst, u, x))
}

/// One communication step of `inst`: set the input (alternating, so every set writes and the
/// outputs are computed again), step, get the state.
#[inline(always)]
fn step(inst: &mut Instance, u: u32, x: u32, k: &mut u64) -> f64 {
    let h = 1e-3;
    let mut out = [0.0];
    inst.set_real(&[u], &[(*k & 1) as f64]).unwrap();
    inst.do_step(*k as f64 * h, h).unwrap();
    *k += 1;
    inst.get_real(&[x], &mut out).unwrap();
    out[0]
}

fn bench(c: &mut Criterion) {
    let (Some((mut i2, u2, x2)), Some((mut i3, u3, x3))) =
        (instance("dahlquist.fmu"), instance("fmi3/dahlquist.fmu"))
    else {
        return;
    };
    let (mut k2, mut k3) = (0u64, 0u64);
    let mut g = c.benchmark_group("glue");
    g.sample_size(30).measurement_time(Duration::from_secs(3));
    // Each sample times the two versions alternately, in chunks of 1000 steps, so that both see
    // the same machine (this one's load moves by 2x between runs); the reported time is one
    // step of each, and the ratio of the sums is printed at the end.
    let (mut t2, mut t3) = (Duration::ZERO, Duration::ZERO);
    g.bench_function("fmi2_plus_fmi3_step", |b| {
        b.iter_custom(|iters| {
            let mut left = iters;
            let (mut s2, mut s3) = (Duration::ZERO, Duration::ZERO);
            while left > 0 {
                let n = left.min(1000);
                let t = Instant::now();
                for _ in 0..n {
                    black_box(step(&mut i2, u2, x2, &mut k2));
                }
                s2 += t.elapsed();
                let t = Instant::now();
                for _ in 0..n {
                    black_box(step(&mut i3, u3, x3, &mut k3));
                }
                s3 += t.elapsed();
                left -= n;
            }
            t2 += s2;
            t3 += s3;
            s2 + s3
        })
    });
    g.finish();
    let steps = k2 as f64;
    println!(
        "glue: FMI 2.0 {:.1} ns/step, FMI 3.0 {:.1} ns/step over {} interleaved steps each: FMI 3.0 / FMI 2.0 = {:.3}",
        t2.as_nanos() as f64 / steps,
        t3.as_nanos() as f64 / steps,
        k2,
        t3.as_secs_f64() / t2.as_secs_f64()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
