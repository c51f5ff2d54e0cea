//! The running accounts of the rotor (issue 14 item 3): contact times, r_max, force maxima and the
//! first wall contact are integrated inside `advance` with the located contact events, so the same
//! run reaches the same values whatever the communication step.

use models::rotor::{ContactLaw, Rotor, RotorInputs, RotorOutputs, RotorParams};
use std::f64::consts::PI;

/// Run to `t_end` in communication steps of `dt` (times as a master accumulates them).
fn run(p: &RotorParams, u: &RotorInputs, t_end: f64, dt: f64) -> RotorOutputs {
    let mut r = Rotor::new(p.clone()).unwrap();
    let n = (t_end / dt).round() as usize;
    let mut t = 0.0;
    for k in 1..=n {
        t = if k == n { t_end } else { t + dt };
        r.advance(t, u).unwrap();
    }
    r.outputs(u)
}

fn accounts(o: &RotorOutputs) -> [(&'static str, f64); 6] {
    [
        ("wall.contact_time", o.wall_contact_time),
        ("pin.contact_time", o.pin_contact_time),
        ("r_max", o.r_max),
        ("wall.force_max", o.wall_force_max),
        ("pin.force_max", o.pin_force_max),
        ("wall.first_contact", o.wall_first_contact),
    ]
}

/// The scenarios: pin impacts of the S11 run-up (four pins at 1.1 L_min, 5 T_min), the same with
/// the restitution law at pin e = 0.7, and wall contact in the seed's backward-whirl case (S8:
/// chattering, then rolling).
fn scenarios() -> Vec<(&'static str, RotorParams, RotorInputs, f64)> {
    let d = RotorParams::default();
    let mut pins = RotorInputs { torque: 5.0 * d.t_min(), ..Default::default() };
    pins.protrusion[..4].fill(1.74859e-3);
    let mut law1 = RotorParams { contact_law: ContactLaw::Restitution, ..d.clone() };
    law1.pin.e = 0.7;
    let s8 =
        RotorParams { pin_count: 0, q0: [0.0, 0.9 * d.gap(), 0.0, -0.1, 0.0, 2.0 * PI * 3.2], ..d.clone() };
    vec![
        ("S11 pins", d, pins, 3.0),
        ("S11 pins, restitution 0.7", law1, pins, 3.0),
        ("S8 wall", s8, RotorInputs::default(), 1.0),
    ]
}

/// 1 ms and 20 ms communication steps. The two step sequences give trajectories that differ by
/// the integrator's error (the state at the end differs by ~1e-8 relative at the default rtol
/// 1e-8), and the accounts follow the trajectory: at rtol 1e-11 the 1e-9 holds (measured
/// up to 5e-10: the S8 wall force maximum); at the default rtol they agree to 4e-8. An account
/// taken at the communication points only would differ by orders of magnitude (a 55 us pin
/// impact inside a 20 ms step).
#[test]
fn accounts_do_not_depend_on_the_communication_step() {
    for (name, mut p, u, t_end) in scenarios() {
        for (rtol, bound) in [(1e-8, 1e-6), (1e-11, 1e-9)] {
            p.rtol = rtol;
            p.atol = rtol * 1e-3;
            let fine = run(&p, &u, t_end, 1e-3);
            let coarse = run(&p, &u, t_end, 2e-2);
            for ((n, a), (_, b)) in accounts(&fine).into_iter().zip(accounts(&coarse)) {
                let rel = (a - b).abs() / a.abs().max(1e-300);
                println!("{name}, rtol {rtol:e}: {n} = {a:.15e} (1 ms) vs {b:.15e} (20 ms): rel. {rel:.1e}");
                assert!(rel <= bound || a == b, "{name}, rtol {rtol:e}: {n} = {a} at 1 ms but {b} at 20 ms");
            }
        }
    }
}
