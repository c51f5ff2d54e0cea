//! 20 s run-ups from rest at 5 T_min (S11 and the no-pin case of O7, docs/model.md), advanced in
//! 1 ms communication steps as an FMU master would. `cargo bench -p models --bench runup`.
//! RTOL=1e-7 (env) changes the tolerance; the RHS counts are printed once per case.
//! `runup_20s_5tmin_nopins_stick` is the no-pin case with `friction.law = 1` (Coulomb with stick).
//! `flagship_20s_active_pins` is the closed loop of studies/flagship.toml, case active-pins
//! (rotor, controller, pins by Gauss-Seidel in the study's order, 20 s at 1 ms), on the models in
//! process: what the three FMUs compute, without the FMI layer and the master.
//!
//! The pin cases are chaotic: any rounding change redraws the impact sequence of one run, and
//! with it the work (tens of percent). So they are timed as the mean of an ensemble of
//! [`ENSEMBLE`] runs started k 3e-8 m apart (`flagship::member`), reported per run; the single
//! unperturbed run is kept beside it (`*_single`) for its trace.

#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use models::rotor::{FrictionLaw, Rotor, RotorInputs, RotorParams};
use std::time::{Duration, Instant};

/// Runs per ensemble of a chaotic case.
const ENSEMBLE: u32 = 8;

#[path = "../tests/common/flagship.rs"]
mod flagship;

fn setup(pins: bool) -> (Rotor, RotorInputs) {
    setup_member(pins, 0)
}

/// Ensemble member `k` of the run-up (`flagship::member`).
fn setup_member(pins: bool, k: u32) -> (Rotor, RotorInputs) {
    let rtol = std::env::var("RTOL").ok().and_then(|v| v.parse().ok()).unwrap_or(RotorParams::default().rtol);
    flagship::runup_case(pins, flagship::member(RotorParams { rtol, ..Default::default() }, k as usize))
}

fn runup(mut r: Rotor, u: &RotorInputs) -> Rotor {
    for k in 1..=20_000 {
        r.advance(k as f64 * 1e-3, u).expect("run-up");
    }
    r
}

/// The flagship closed loop from the start of `p`; returns the rotor at 20 s.
fn flagship(p: RotorParams) -> Rotor {
    let mut rotor = Rotor::new(p).expect("valid");
    let mut others = flagship::Loop::default();
    let mut ru = RotorInputs { torque: flagship::TORQUE, ..Default::default() };
    for k in 1..=20_000 {
        let t = k as f64 * 1e-3;
        let o = rotor.step(t, &ru).expect("rotor");
        others.step(t, &o, &mut ru);
    }
    rotor
}

/// Prints what the run `done` did: the integrator's counts, the final Ω and the impacts.
fn summary(name: &str, extra: &str, done: &Rotor, u: &RotorInputs) {
    let o = done.outputs(u);
    eprintln!(
        "{name}: {extra}{:?}, final omega {:.3} rad/s, wall impacts {}, pin impacts {}",
        done.stats(),
        o.omega,
        o.impacts_wall,
        o.impacts_pins
    );
}

/// Times `f` as rotor/`name`: 10 samples in 5 s (a 20 s run takes about a second).
fn time<O>(c: &mut Criterion, name: &str, mut f: impl FnMut() -> O) {
    let mut g = c.benchmark_group("rotor");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    g.bench_function(name, |b| b.iter(&mut f));
    g.finish();
}

/// Times the mean of `run(k)` over the ensemble k = 0..[`ENSEMBLE`] as rotor/`name`.
fn time_ensemble<O>(c: &mut Criterion, name: &str, mut run: impl FnMut(u32) -> O) {
    let mut g = c.benchmark_group("rotor");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let t0 = Instant::now();
            for _ in 0..iters {
                for k in 0..ENSEMBLE {
                    std::hint::black_box(run(k));
                }
            }
            t0.elapsed() / ENSEMBLE
        })
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let only = std::env::var("RUNUP_ONLY").ok();
    let run = |name: &str| only.as_deref().is_none_or(|o| name.contains(o));
    if run("flagship") {
        summary("flagship_20s_active_pins", "", &flagship(RotorParams::default()), &RotorInputs::default());
        time(c, "flagship_20s_active_pins_single", || flagship(RotorParams::default()));
        time_ensemble(c, "flagship_20s_active_pins", |k| {
            flagship(flagship::member(RotorParams::default(), k as usize))
        });
    }
    let (r, u) = setup(true);
    if run("runup_20s_5tmin_4pins") {
        let name = "runup_20s_5tmin_4pins";
        summary(name, &format!("rtol {:e}, ", r.params().rtol), &runup(r.clone(), &u), &u);
        time(c, "runup_20s_5tmin_4pins_single", || runup(r.clone(), &u));
        time_ensemble(c, name, |k| {
            let (rk, uk) = setup_member(true, k);
            runup(rk, &uk)
        });
    }
    // Without pins the run rolls on the wall and is not chaotic: one run is the figure, with
    // the regularised friction (the default) and with Coulomb friction and stick.
    for (name, law) in [
        ("runup_20s_5tmin_nopins", FrictionLaw::Regularised),
        ("runup_20s_5tmin_nopins_stick", FrictionLaw::Stick),
    ] {
        if !run(name) {
            continue;
        }
        let (mut r, u) = setup(false);
        let p = RotorParams { friction_law: law, ..r.params().clone() };
        r = Rotor::new(p).expect("valid");
        summary(name, &format!("rtol {:e}, ", r.params().rtol), &runup(r.clone(), &u), &u);
        time(c, name, || runup(r.clone(), &u));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
