//! 20 s run-ups from rest at 5 T_min (S11 and the no-pin case of O7, docs/model.md), advanced in
//! 1 ms communication steps as an FMU master would. `cargo bench -p models --bench runup`.
//! RTOL=1e-7 (env) changes the tolerance; the RHS counts are printed once per case.

use criterion::{criterion_group, criterion_main, Criterion};
use models::geometry::min_protrusion;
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

fn bench(c: &mut Criterion) {
    for pins in [true, false] {
        let (r, u) = setup(pins);
        let name = if pins { "runup_20s_5tmin_4pins" } else { "runup_20s_5tmin_nopins" };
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
