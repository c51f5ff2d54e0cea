//! 20 s run-ups from rest at 5 T_min (S11 and the no-pin case of O7, docs/model.md), advanced in
//! 1 ms communication steps as an FMU master would. `cargo bench -p models --bench runup`.
//! RTOL=1e-7 (env) changes the tolerance; the RHS counts are printed once per case.
//! `flagship_20s_active_pins` is the closed loop of studies/flagship.toml, case active-pins
//! (rotor, controller, pins by Gauss-Seidel in the study's order, 20 s at 1 ms), on the models in
//! process: what the three FMUs compute, without the FMI layer and the master.

use criterion::{criterion_group, criterion_main, Criterion};
use models::controller::{Controller, ControllerInputs, ControllerParams};
use models::geometry::min_protrusion;
use models::pins::{PinBank, PinInputs, PinParams};
use models::rotor::{Rotor, RotorInputs, RotorParams};
use std::time::Duration;

fn setup(pins: bool) -> (Rotor, RotorInputs) {
    let rtol = std::env::var("RTOL").ok().and_then(|v| v.parse().ok()).unwrap_or(RotorParams::default().rtol);
    let p = RotorParams { pin_count: if pins { 4 } else { 0 }, rtol, ..Default::default() };
    let mut u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    if pins {
        let l = 1.1 * min_protrusion(p.r_disc, p.r_bearing, 4);
        u.protrusion[..4].fill(l);
    }
    (Rotor::new(p).expect("defaults are valid"), u)
}

fn runup(mut r: Rotor, u: &RotorInputs) -> Rotor {
    for k in 1..=20_000 {
        r.advance(k as f64 * 1e-3, u).expect("run-up");
    }
    r
}

/// The flagship closed loop; returns the rotor at 20 s.
fn flagship() -> Rotor {
    let mut rotor = Rotor::new(RotorParams::default()).expect("valid");
    let cp = ControllerParams { f_res: [2.229047, 0.0, 0.0, 0.0], ..Default::default() };
    let mut ctl = Controller::new(cp).expect("valid");
    let mut pins = PinBank::new(PinParams::default()).expect("valid");
    let mut ru = RotorInputs { torque: 0.03378703, ..Default::default() };
    let mut inserted = pins.outputs().inserted;
    for k in 1..=20_000 {
        let t = k as f64 * 1e-3;
        let o = rotor.step(t, &ru).expect("rotor");
        let ci = ControllerInputs { x: o.x, y: o.y, theta: o.theta, omega: o.omega, inserted };
        ctl.advance(t, &ci).expect("controller");
        let pi = PinInputs { command: ctl.outputs().command, force: o.pin_force_peak, ..Default::default() };
        pins.advance(t, &pi).expect("pins");
        let po = pins.outputs();
        inserted = po.inserted;
        ru.protrusion = po.protrusion;
    }
    rotor
}

fn bench(c: &mut Criterion) {
    let only = std::env::var("RUNUP_ONLY").ok();
    let run = |name: &str| only.as_deref().is_none_or(|o| name.contains(o));
    if run("flagship") {
        let done = flagship();
        let o = done.outputs(&RotorInputs::default());
        eprintln!(
            "flagship_20s_active_pins: {:?}, final omega {:.3} rad/s, wall impacts {}, pin impacts {}",
            done.stats(),
            o.omega,
            o.impacts_wall,
            o.impacts_pins
        );
        let mut g = c.benchmark_group("rotor");
        g.sample_size(10);
        g.measurement_time(Duration::from_secs(5));
        g.bench_function("flagship_20s_active_pins", |b| b.iter(flagship));
        g.finish();
    }
    for pins in [true, false] {
        let (r, u) = setup(pins);
        let name = if pins { "runup_20s_5tmin_4pins" } else { "runup_20s_5tmin_nopins" };
        if !run(name) {
            continue;
        }
        let done = runup(r.clone(), &u);
        let o = done.outputs(&u);
        eprintln!(
            "{name}: rtol {:e}, {:?}, final omega {:.3} rad/s, wall impacts {}, pin impacts {}",
            r.params().rtol,
            done.stats(),
            o.omega,
            o.impacts_wall,
            o.impacts_pins
        );
        let mut g = c.benchmark_group("rotor");
        g.sample_size(10);
        g.measurement_time(Duration::from_secs(5));
        g.bench_function(name, |b| b.iter(|| runup(r.clone(), &u)));
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
