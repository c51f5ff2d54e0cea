//! The plant's right-hand side, `models::rotor::rhs` (docs/model.md, plant), at three states of a
//! run-up: free flight, wall contact, and contact with one of 4 pins at 1.1 L_min.
//! `cargo bench -p models --bench rhs`.
//!
//! `models::rotor::rhs` is the public entry: it builds the plant from the parameters and inputs
//! (one sin_cos per active pin tip, 2 sqrt for the damping constants, a few divisions) and then
//! evaluates the same function the integrator calls, so these figures are an upper bound on one
//! evaluation as the integrator sees it (it builds its plant once per communication step).
//! The run-up bench (`--bench runup`) prints the RHS counts of the 20 s run-ups; run-up time
//! divided by RHS count is the cost per evaluation including the integrator's own work.

#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use models::geometry::min_protrusion;
use models::rotor::{penetrations, rhs, RotorInputs, RotorParams};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let p4 = RotorParams { pin_count: 4, ..Default::default() };
    let p0 = RotorParams { pin_count: 0, ..Default::default() };
    let l = 1.1 * min_protrusion(p4.r_disc, p4.r_bearing, 4);
    let mut u4 = RotorInputs { torque: 5.0 * p4.t_min(), ..Default::default() };
    u4.protrusion[..4].fill(l);
    let u0 = RotorInputs { torque: 5.0 * p0.t_min(), ..Default::default() };
    let r0 = p0.gap();
    // (x, y, theta, vx, vy, omega)
    let free = [1.0e-3, -0.5e-3, 1.0, 0.02, 0.03, 10.0];
    // 10 um into the wall along 30 degrees, sliding.
    let (s, cth) = (30f64.to_radians()).sin_cos();
    let wall = [(r0 + 1e-5) * cth, (r0 + 1e-5) * s, 2.0, -0.05, 0.08, 12.0];
    // 1 um into pin 1 (at angle 0): its tip is at R_b - L; the disc reaches it at x = R_b - L - R_d.
    let xp = p4.r_bearing - l - p4.r_disc + 1e-6;
    let pin = [xp, 1e-4, 3.0, 0.01, 0.05, 14.0];

    assert!(penetrations(&p4, free[0], free[1], &u4.protrusion).iter().all(|&d| d < 0.0));
    assert!(penetrations(&p0, wall[0], wall[1], &u0.protrusion)[0] > 0.0);
    let gp = penetrations(&p4, pin[0], pin[1], &u4.protrusion);
    assert!(gp[1] > 0.0 && gp[0] < 0.0, "{gp:?}");

    let mut g = c.benchmark_group("rotor_rhs");
    g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    for (name, p, u, q) in [
        ("free_flight_4pins", &p4, &u4, free),
        ("wall_contact_nopins", &p0, &u0, wall),
        ("pin_contact_4pins", &p4, &u4, pin),
    ] {
        g.bench_function(name, |b| b.iter(|| rhs(black_box(p), black_box(u), black_box(&q))));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
