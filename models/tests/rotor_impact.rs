//! Oracles of the restitution contact law (`contact.law = 1`, issue 14 item 2): head-on impacts
//! of the bare disc (k1 = c1 = eps = 0, no friction, no spin) on one pin and on the wall.
//!
//! What is independent of the model: the restitution e each run is given; the energy E0 = m v^2/2
//! it starts with; and, for the force, the law K delta^n (1 + D delta_dot) written out here with
//! D = alpha / v_in and alpha solved here by bisection on phi(alpha) = phi(-e alpha),
//! phi(u) = u - ln(1 + u) (Carvalho & Martins 2019; see models/src/rotor/contact/restitution.rs).

use models::params::Choice;
use models::rotor::{ContactLaw, Rotor, RotorInputs, RotorOutputs, RotorParams};
use std::f64::consts::PI;

const RESTITUTIONS: [f64; 6] = [0.3, 0.5, 0.7, 0.9, 0.95, 1.0];
const SPEEDS: [f64; 5] = [0.01, 0.03, 0.1, 0.3, 1.0];
/// Pin protrusion of the pin cases, m.
const L: f64 = 1e-3;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Target {
    Wall,
    Pin,
}

/// Stiffness for exponent n: the defaults (N/m) at n = 1; at n = 1.5 Hertz-like values in
/// N/m^1.5 (a steel ball tip of radius ~5 mm on steel: 4/3 E* sqrt(R) ~ 1e10; the wall three
/// times that, giving the 1e8 N/m wall's 11 um penetration at 0.07 m/s).
fn stiffness(target: Target, n: f64) -> f64 {
    match (target, n == 1.0) {
        (Target::Wall, true) => RotorParams::default().wall.k,
        (Target::Pin, true) => RotorParams::default().pin.k,
        (Target::Wall, false) => 3e10,
        (Target::Pin, false) => 1e10,
    }
}

/// The bare disc moving along +x at `v` toward the wall or toward one pin at angle 0, 1 ms
/// before it touches.
fn setup(target: Target, e: f64, n: f64, v: f64) -> (RotorParams, RotorInputs) {
    let mut p = RotorParams {
        k1: 0.0,
        c1: 0.0,
        eps: 0.0,
        contact_law: ContactLaw::Restitution,
        ..Default::default()
    };
    p.inertia = p.m * p.r_disc * p.r_disc / 2.0;
    p.wall.mu = 0.0;
    p.pin.mu = 0.0;
    let mut u = RotorInputs::default();
    let x_touch = match target {
        Target::Wall => {
            p.pin_count = 0;
            p.wall.e = e;
            p.wall.n = n;
            p.wall.k = stiffness(target, n);
            p.gap()
        }
        Target::Pin => {
            p.pin_count = 1;
            p.pin_angles[0] = 0.0;
            u.protrusion[0] = L;
            p.pin.e = e;
            p.pin.n = n;
            p.pin.k = stiffness(target, n);
            p.gap() - L
        }
    };
    p.q0 = [x_touch - v * 1e-3, 0.0, 0.0, v, 0.0, 0.0];
    (p, u)
}

fn phi(u: f64) -> f64 {
    u - u.ln_1p()
}

/// alpha with phi(alpha) = phi(-e alpha), by bisection on b = e alpha in (0, 1).
fn alpha(e: f64) -> f64 {
    if e == 1.0 {
        return 0.0;
    }
    // g(b) = phi(b / e) - phi(-b): > 0 for small b, -> -inf as b -> 1.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let b = 0.5 * (lo + hi);
        if phi(b / e) - phi(-b) > 0.0 {
            lo = b;
        } else {
            hi = b;
        }
    }
    0.5 * (lo + hi) / e
}

/// Normal force on the obstacle from the outputs.
fn force(target: Target, o: &RotorOutputs) -> f64 {
    match target {
        Target::Wall => o.wall_force,
        Target::Pin => o.pin_force[0],
    }
}

/// Penetration and its rate, from the state (head-on along x).
fn penetration(target: Target, p: &RotorParams, o: &RotorOutputs) -> (f64, f64) {
    match target {
        Target::Wall => (o.x - p.gap(), o.vx),
        Target::Pin => (o.x - (p.gap() - L), o.vx),
    }
}

struct Impact {
    /// Rebound speed / approach speed.
    ratio: f64,
    /// max |E + D - W - E0| / E0 over the samples.
    balance: f64,
    /// Smallest force sampled in contact, and the largest deviation from the law as written
    /// here, relative to the impact's peak force.
    min_force: f64,
    law_error: f64,
    impacts: u64,
}

/// Run one impact in communication steps of about 1/200 of its duration until the disc has left
/// the obstacle and flown a while.
fn impact(target: Target, e: f64, n: f64, v: f64) -> Impact {
    let (p, u) = setup(target, e, n, v);
    let k = stiffness(target, n);
    // Undamped impact duration pi delta*/v, delta* = ((n+1) m v^2 / (2K))^(1/(n+1)).
    let depth = ((n + 1.0) * p.m * v * v / (2.0 * k)).powf(1.0 / (n + 1.0));
    let duration = std::f64::consts::PI * depth / v;
    let dt = duration / 200.0;
    let e0 = 0.5 * p.m * v * v;
    let d = alpha(e) / v;
    let mut r = Rotor::new(p.clone()).unwrap();
    let (mut balance, mut min_force, mut law_error, mut peak) = (0.0f64, f64::INFINITY, 0.0f64, 0.0f64);
    let t_end = 1e-3 + 3.0 * duration;
    let steps = (t_end / dt).ceil() as usize;
    let mut o = r.outputs(&u);
    for i in 1..=steps {
        r.advance(i as f64 * dt, &u).unwrap();
        o = r.outputs(&u);
        balance = balance.max((o.energy + o.dissipated - o.work_in - e0).abs() / e0);
        let (delta, ddot) = penetration(target, &p, &o);
        if delta > 0.0 {
            let f = force(target, &o);
            min_force = min_force.min(f);
            let expected = k * delta.powf(n) * (1.0 + d * ddot);
            law_error = law_error.max((f - expected).abs());
            peak = peak.max(expected);
        }
    }
    let (delta, _) = penetration(target, &p, &o);
    assert!(delta < 0.0, "{target:?} e {e} n {n} v {v}: still in contact at the end");
    let impacts = match target {
        Target::Wall => o.impacts_wall,
        Target::Pin => o.impacts_pins,
    };
    Impact { ratio: -o.vx / v, balance, min_force, law_error: law_error / peak, impacts }
}

/// The grid of issue 14: e in {0.3 .. 1}, v from 0.01 to 1 m/s, n = 1 and 1.5, pin and wall.
/// Rebound ratio within 2 % of e (measured: far closer, see the printed table); energy balance
/// E + D - W = E0; the force follows the law and is never tensile, i.e. the clip N >= 0 never
/// acts in an isolated impact (1 + D delta_dot > 0 up to release: no sticking); one contact
/// onset per impact.
#[test]
fn head_on_impacts_rebound_with_the_given_restitution() {
    let mut worst_ratio: f64 = 0.0;
    let mut worst_balance: f64 = 0.0;
    let mut worst_law: f64 = 0.0;
    for target in [Target::Wall, Target::Pin] {
        for n in [1.0, 1.5] {
            for e in RESTITUTIONS {
                for v in SPEEDS {
                    let m = impact(target, e, n, v);
                    let rel = (m.ratio / e - 1.0).abs();
                    println!(
                        "{target:?} n {n} e {e} v {v}: ratio {:.9} (rel. error {rel:.1e}), balance {:.1e}, law {:.1e}, min N {:.3e}",
                        m.ratio, m.balance, m.law_error, m.min_force
                    );
                    assert!(rel < 0.02, "{target:?} n {n} e {e} v {v}: rebound ratio {}", m.ratio);
                    // The damping is exact, not a fit: the ratio is e to the integrator's error.
                    assert!(rel < 1e-6, "{target:?} n {n} e {e} v {v}: rebound ratio {}", m.ratio);
                    assert_eq!(m.impacts, 1, "{target:?} n {n} e {e} v {v}: one contact onset");
                    assert!(m.min_force > 0.0, "{target:?} n {n} e {e} v {v}: force {}", m.min_force);
                    assert!(m.law_error < 1e-9, "{target:?} n {n} e {e} v {v}: law error {}", m.law_error);
                    assert!(m.balance < 1e-7, "{target:?} n {n} e {e} v {v}: energy balance {}", m.balance);
                    worst_ratio = worst_ratio.max(rel);
                    worst_balance = worst_balance.max(m.balance);
                    worst_law = worst_law.max(m.law_error);
                }
            }
        }
    }
    println!(
        "worst: rebound ratio {worst_ratio:.2e}, energy balance {worst_balance:.2e}, law {worst_law:.2e}"
    );
}

/// e = 1: the restitution law is a nonlinear spring; the impact conserves E (no dissipation,
/// nothing dissipated) to the integrator's tolerance, at the default and a tight tolerance.
#[test]
fn elastic_restitution_conserves_energy() {
    for target in [Target::Wall, Target::Pin] {
        for n in [1.0, 1.5] {
            for (rtol, bound) in [(1e-8, 1e-7), (1e-11, 1e-10)] {
                let (mut p, u) = setup(target, 1.0, n, 0.1);
                p.rtol = rtol;
                p.atol = rtol * 1e-3;
                let e0 = 0.5 * p.m * 0.01;
                let mut r = Rotor::new(p).unwrap();
                let mut drift: f64 = 0.0;
                for i in 1..=400 {
                    r.advance(i as f64 * 1e-5, &u).unwrap();
                    let o = r.outputs(&u);
                    drift = drift.max((o.energy / e0 - 1.0).abs());
                    assert_eq!(o.dissipated, 0.0);
                }
                let o = r.outputs(&u);
                assert!(o.impacts_wall + o.impacts_pins == 1);
                println!("{target:?} n {n} rtol {rtol:e}: max |E/E0 - 1| = {drift:.2e}");
                assert!(drift < bound, "{target:?} n {n} rtol {rtol:e}: |E/E0 - 1| up to {drift:e}");
            }
        }
    }
}

/// The accounts of one undamped linear impact (e = 1, n = 1), from closed forms: it lasts half a
/// period pi sqrt(m/k), peaks at the force v sqrt(k m) and the depth v sqrt(m/k), and begins 1 ms
/// after the start; the same whether the communication step is 1 us or 20 ms (40 impacts long).
/// At rtol 1e-11 (the penetration is 16 um, so the default atol 1e-11 m alone allows 1e-6).
#[test]
fn accounts_of_an_elastic_linear_impact() {
    for target in [Target::Wall, Target::Pin] {
        for dt in [1e-6f64, 2e-2] {
            let v = 0.1;
            let (mut p, u) = setup(target, 1.0, 1.0, v);
            (p.rtol, p.atol) = (1e-11, 1e-14);
            let k = stiffness(target, 1.0);
            let mut r = Rotor::new(p.clone()).unwrap();
            let n = (2e-2 / dt).round() as usize;
            for i in 1..=n {
                r.advance(i as f64 * dt, &u).unwrap();
            }
            let o = r.outputs(&u);
            let half = std::f64::consts::PI * (p.m / k).sqrt();
            let (time, force, first) = match target {
                Target::Wall => (o.wall_contact_time, o.wall_force_max, o.wall_first_contact),
                Target::Pin => (o.pin_contact_time, o.pin_force_max, o.wall_first_contact),
            };
            let touch = match target {
                Target::Wall => p.gap(),
                Target::Pin => p.gap() - L,
            };
            let rel = |a: f64, b: f64| (a / b - 1.0).abs();
            println!(
                "{target:?} dt {dt:e}: contact {time:.12e} (pi sqrt(m/k) {half:.12e}), force max {force:.9e}, r_max {:.12e}",
                o.r_max
            );
            assert!(rel(time, half) < 1e-8, "{target:?} dt {dt}: contact time {time} vs {half}");
            assert!(rel(force, v * (k * p.m).sqrt()) < 1e-8, "{target:?} dt {dt}: force max {force}");
            assert!(
                rel(o.r_max, touch + v * (p.m / k).sqrt()) < 1e-10,
                "{target:?} dt {dt}: r_max {}",
                o.r_max
            );
            match target {
                Target::Wall => assert!((first - 1e-3).abs() < 1e-12, "first wall contact at {first}"),
                Target::Pin => assert_eq!(first, -1.0, "the pin case never touches the wall"),
            }
            assert_eq!(o.wall_contact_time + o.pin_contact_time, time, "{target:?}: only one kind touched");
        }
    }
}

/// Out-of-range restitution and exponent are refused with the variable's name and range.
#[test]
fn restitution_parameters_are_validated_by_name() {
    type Set = fn(&mut RotorParams);
    let cases: [(Set, &str, &str); 5] = [
        (|p| p.wall.e = 0.0, "wall.e = 0", "(0, 1]"),
        (|p| p.pin.e = 1.0 + 1e-12, "pin.e", "(0, 1]"),
        (|p| p.wall.n = f64::NAN, "wall.n = NaN", "[1, 3]"),
        (|p| p.pin.n = 0.99, "pin.n = 0.99", "[1, 3]"),
        (|p| p.wall.e = -0.5, "wall.e = -0.5", "(0, 1]"),
    ];
    for (set, name, allowed) in cases {
        let mut p = RotorParams { contact_law: ContactLaw::Restitution, ..Default::default() };
        set(&mut p);
        let msg = Rotor::new(p).unwrap_err().to_string();
        assert!(msg.contains(name) && msg.contains(allowed), "{msg}");
    }
    assert_eq!(ContactLaw::from_index(2).unwrap_err().name, "contact.law");
}

/// A free circular orbit at the shaft's natural frequency (no unbalance, no damping, no
/// contact): the whirl angle travelled is omega_n t, at a coarse and a fine communication step.
#[test]
fn the_whirl_travel_of_a_circular_orbit_is_omega_n_t() {
    let mut p = RotorParams { eps: 0.0, c1: 0.0, pin_count: 0, ..Default::default() };
    let wn = (p.k1 / p.m).sqrt();
    let r = 1e-3;
    p.q0 = [r, 0.0, 0.0, 0.0, r * wn, 0.0];
    for h in [1e-2_f64, 1e-3] {
        let mut rotor = Rotor::new(p.clone()).unwrap();
        let u = RotorInputs::default();
        for k in 1..=(2.0 / h).round() as usize {
            rotor.advance(k as f64 * h, &u).unwrap();
        }
        let got = rotor.outputs(&u).whirl_travel;
        assert!((got - 2.0 * wn).abs() < 1e-6 * 2.0 * wn, "h = {h}: {got} rad, want {}", 2.0 * wn);
    }
}

/// A straight oscillation off the centre, x = a cos(omega_n t) at y = b (a constant load k1 b
/// holds it there): the centre's angle about the bearing centre swings between atan2(b, a) and
/// atan2(b, -a), reversing every half period, so the travel adds |delta phi| of each swing. At a
/// coarse and a fine step, and with an input changed at every call (which drops the steps taken
/// past the point) and without.
#[test]
fn the_whirl_travel_of_a_swinging_centre_counts_each_swing() {
    let (a, b) = (1e-3, 0.5e-3);
    let mut p = RotorParams { eps: 0.0, c1: 0.0, pin_count: 0, ..Default::default() };
    let wn = (p.k1 / p.m).sqrt();
    p.q0 = [a, b, 0.0, 0.0, 0.0, 0.0];
    let stop = 2.0;
    let phi = |t: f64| b.atan2(a * (wn * t).cos());
    let reversals = (0..).map(|k| k as f64 * PI / wn).take_while(|&t| t < stop).chain([stop]);
    let ends: Vec<f64> = reversals.collect();
    let want: f64 = ends.windows(2).map(|w| (phi(w[1]) - phi(w[0])).abs()).sum();
    assert!(want > 8.0 * (PI - 2.0 * (b / a).atan()), "the oracle spans eight swings: {want}");
    for (h, flicker) in [(1e-2_f64, false), (1e-3, false), (1e-3, true)] {
        let mut rotor = Rotor::new(p.clone()).unwrap();
        let mut u = RotorInputs { load: [0.0, p.k1 * b], ..Default::default() };
        for k in 1..=(stop / h).round() as usize {
            if flicker {
                u.torque = if k % 2 == 0 { 0.0 } else { 1e-30 };
            }
            rotor.advance(k as f64 * h, &u).unwrap();
        }
        let got = rotor.outputs(&u).whirl_travel;
        assert!((got - want).abs() < 1e-6 * want, "h = {h}, flicker {flicker}: {got} rad, want {want}");
    }
}
