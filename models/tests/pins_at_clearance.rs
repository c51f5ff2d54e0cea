//! Pins at the full protrusion r0, touching the centred disc (issue 32 item 7): a legal
//! configuration that the restitution law (contact.law 1) ran down to a step size underflow
//! within milliseconds, at e = 1 and at e = 0.7, while the linear law ran it. The disc spun up
//! at 5 T_min chatters on the pins at about 1e-10 m; it must run, with energy bounded by the
//! work put in.

use models::rotor::{ContactLaw, Rotor, RotorInputs, RotorParams};
use std::f64::consts::PI;

/// `count` pins at r0, evenly spaced, under `law`, 0.3 s at 1 ms steps: the energy balance at the
/// end (E + dissipated - work in, against E(0) = 0) and the pin impacts.
fn run(law: ContactLaw, count: usize, e: f64) -> (f64, u64) {
    let mut p = RotorParams { contact_law: law, pin_count: count, ..Default::default() };
    p.pin.e = e;
    for i in 0..count {
        p.pin_angles[i] = 2.0 * PI * i as f64 / count as f64;
    }
    let mut u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    u.protrusion[..count].fill(p.gap());
    let mut r = Rotor::new(p).unwrap();
    for k in 1..=300 {
        r.advance(k as f64 * 1e-3, &u)
            .unwrap_or_else(|err| panic!("{law:?}, e = {e}, {count} pins, t = {k} ms: {err}"));
    }
    let o = r.outputs(&u);
    (o.energy + o.dissipated - o.work_in, o.pin_impacts.iter().sum())
}

#[test]
fn pins_at_zero_clearance_run_under_either_contact_law() {
    for count in [4, 8] {
        for law in [ContactLaw::Linear, ContactLaw::Restitution] {
            let (balance, impacts) = run(law, count, 1.0);
            // The work of 5 T_min over 0.3 s is some 1e-3 J; the balance closes far below it.
            assert!(balance.abs() < 1e-6, "{law:?}, {count} pins: energy balance {balance} J");
            assert!(impacts > 0, "{law:?}, {count} pins: the disc never touched the pins");
        }
    }
}

/// The damped restitution law (e < 1) at r0: its force K delta (1 + D delta_dot) ended each
/// release with a kink that trials past the release kept hitting (underflow at 2.8 ms with 8
/// pins at e = 0.7); it now continues into tension in those trials as the undamped law does.
#[test]
fn damped_restitution_pins_at_zero_clearance_run() {
    for (count, e) in [(4, 0.7), (8, 0.7), (4, 0.3)] {
        let (balance, impacts) = run(ContactLaw::Restitution, count, e);
        assert!(balance.abs() < 1e-6, "e = {e}, {count} pins: energy balance {balance} J");
        assert!(impacts > 0, "e = {e}, {count} pins: the disc never touched the pins");
    }
}
