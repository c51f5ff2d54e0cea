//! One `fmi2DoStep` of 1 ms of each packed FMU, called through the master's instance wrapper
//! (`master::instance::Instance::do_step`: the FMU's own cost plus a health check and a status
//! test, a few ns). `cargo xtask pack` writes target/fmu/*.fmu; a missing FMU is skipped.
//! `cargo bench -p master --bench fmu_step`.
//!
//! A doStep's cost depends on the state (free flight, contact, pulses), so each bench is the
//! mean over the first `HORIZON` seconds of a fixed scenario, restarted from t = 0 whenever the
//! horizon is reached (instantiation and initialization are not timed; inputs that change with
//! time are set outside the timed region):
//!
//! - `rotor_runup_4pins`: drive.torque = 5 T_min, 4 pins at 1.1 L_min (pin impacts);
//! - `rotor_runup_nopins`: the same with pin.count = 0 (wall impacts);
//! - `pins_insert`: command = 1 from t = 0 (stepper pulses at 100 Hz, no load);
//! - `controller_runup`: x, y, theta, omega of a synthetic run-up (Hall edges, moving average);
//! - `dahlquist`: the trivial FMU (the floor: an empty step through a function pointer).
#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use master::instance::{Fmu, Instance, InstanceOptions};
use master::model_description::Value;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

const H: f64 = 1e-3;
const HORIZON_STEPS: u64 = 2000; // 2 s at 1 ms
/// 5 T_min of the Appendix-A rotor, N m (studies/flagship.toml).
const TORQUE: f64 = 0.03378703;
/// 1.1 L_min for 4 pins, m (the pins FMU's insert_length).
const L_PIN: f64 = 0.00174859;

fn fmu(name: &str) -> Option<Arc<Fmu>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../target/fmu/{name}.fmu"));
    if !p.is_file() {
        eprintln!("SKIP fmu_step/{name}: {} not found (run `cargo xtask pack`)", p.display());
        return None;
    }
    Some(Fmu::load(&p).expect("load FMU"))
}

type Inputs = fn(f64) -> Vec<(&'static str, f64)>;

struct Scenario {
    name: &'static str,
    fmu: &'static str,
    start: Vec<(&'static str, Value)>,
    inputs: Option<Inputs>,
}

fn fresh(fmu: &Arc<Fmu>, s: &Scenario) -> Instance {
    let mut inst = Instance::new(fmu, "bench", InstanceOptions::default()).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    for (name, v) in &s.start {
        let var = fmu.md.variable(name).unwrap_or_else(|| panic!("{}: no variable {name}", s.fmu));
        inst.set(var, v).unwrap();
    }
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    inst
}

fn controller_inputs(t: f64) -> Vec<(&'static str, f64)> {
    // A run-up at constant angular acceleration 6 rad/s^2 with a 1 mm whirl.
    let (a, r) = (6.0, 1e-3);
    let th = 0.5 * a * t * t;
    vec![("x", r * th.cos()), ("y", r * th.sin()), ("theta", th), ("omega", a * t)]
}

fn scenarios() -> Vec<Scenario> {
    let pins = |n: i32| {
        let mut v = vec![("drive.torque", Value::Real(TORQUE)), ("pin.count", Value::Integer(n))];
        if n > 0 {
            v.extend([
                ("pin[1].protrusion", Value::Real(L_PIN)),
                ("pin[2].protrusion", Value::Real(L_PIN)),
                ("pin[3].protrusion", Value::Real(L_PIN)),
                ("pin[4].protrusion", Value::Real(L_PIN)),
            ]);
        }
        v
    };
    vec![
        Scenario { name: "rotor_runup_4pins", fmu: "rotor", start: pins(4), inputs: None },
        Scenario { name: "rotor_runup_nopins", fmu: "rotor", start: pins(0), inputs: None },
        Scenario {
            name: "pins_insert",
            fmu: "pins",
            start: vec![("command", Value::Integer(1))],
            inputs: None,
        },
        Scenario {
            name: "controller_runup",
            fmu: "controller",
            start: vec![("f_res[1]", Value::Real(2.229047))],
            inputs: Some(controller_inputs),
        },
        Scenario { name: "dahlquist", fmu: "dahlquist", start: vec![], inputs: None },
    ]
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fmu_do_step_1ms");
    g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(2));
    for s in scenarios() {
        let Some(fmu) = fmu(s.fmu) else { continue };
        let vrs: Vec<(u32, &'static str)> = s
            .inputs
            .map(|f| f(0.0).iter().map(|(n, _)| (fmu.md.variable(n).unwrap().value_reference, *n)).collect())
            .unwrap_or_default();
        g.bench_function(s.name, |b| {
            b.iter_custom(|iters| {
                let mut inst = fresh(&fmu, &s);
                let mut k = 0u64;
                let mut total = Duration::ZERO;
                let mut left = iters;
                while left > 0 {
                    if k == HORIZON_STEPS {
                        inst = fresh(&fmu, &s);
                        k = 0;
                    }
                    let n = left.min(HORIZON_STEPS - k);
                    if let Some(f) = s.inputs {
                        // Inputs change every step: time each doStep alone (two clock reads,
                        // ~20-40 ns, are included in the figure).
                        for _ in 0..n {
                            let t = k as f64 * H;
                            for ((vr, _), (_, v)) in vrs.iter().zip(f(t)) {
                                inst.set_real(&[*vr], &[v]).unwrap();
                            }
                            let t0 = Instant::now();
                            inst.do_step(t, (k + 1) as f64 * H - t).unwrap();
                            total += t0.elapsed();
                            k += 1;
                        }
                    } else {
                        let t0 = Instant::now();
                        for _ in 0..n {
                            let t = k as f64 * H;
                            inst.do_step(t, (k + 1) as f64 * H - t).unwrap();
                            k += 1;
                        }
                        total += t0.elapsed();
                    }
                    left -= n;
                }
                total
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
