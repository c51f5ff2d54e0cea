//! Peak contact loads and per-pin impact counts over one `advance` call: an impact (~55 us on a
//! pin) is far shorter than a communication step, so the pins' lost-step logic needs the peak.

use models::rotor::{Rotor, RotorInputs, RotorParams};

#[test]
fn head_on_pin_impact_peaks_at_v_sqrt_k_m() {
    let v = 0.05;
    let p = RotorParams {
        eps: 0.0,
        k1: 0.0,
        c1: 0.0,
        pin: models::rotor::ContactParams { mu: 0.0, ..RotorParams::default().pin },
        q0: [0.0, 0.0, 0.0, v, 0.0, 0.0],
        ..Default::default()
    };
    let l = 1.74859e-3;
    let u = RotorInputs { protrusion: [l, l, l, l, 0.0, 0.0, 0.0, 0.0], ..Default::default() };
    let mut r = Rotor::new(p.clone()).unwrap();
    // the gap toward the pin at 0 deg is r0 - L = 3.25 mm: reached after 65 ms
    r.advance(0.06, &u).unwrap();
    assert_eq!(r.outputs(&u).pin_force_peak, [0.0; 8]);
    r.advance(0.075, &u).unwrap();
    let o = r.outputs(&u);
    // a linear spring meets a free mass head on: delta_max = v sqrt(m/K), N_max = v sqrt(K m)
    let expected = v * (p.pin.k * p.m).sqrt();
    assert!((o.pin_force_peak[0] / expected - 1.0).abs() < 1e-3, "{} vs {expected}", o.pin_force_peak[0]);
    assert_eq!(o.pin_force[0], 0.0, "the impact is over by the end of the call");
    assert_eq!(o.pin_impacts, [1, 0, 0, 0, 0, 0, 0, 0]);
    assert_eq!(o.impacts_pins, 1);
    assert!((o.vx + v).abs() < 1e-6, "elastic: comes back at -v, {}", o.vx);
    // the next call starts afresh
    r.advance(0.08, &u).unwrap();
    assert_eq!(r.outputs(&u).pin_force_peak, [0.0; 8]);
}

#[test]
fn prescribed_drive_torque_is_the_torque_that_holds_the_spin() {
    // In wall contact with friction, an unbalance and a load: every moment term is present.
    let p = RotorParams {
        drive_mode: models::rotor::DriveMode::Prescribed,
        q0: [5.001e-3, 0.0, 0.3, 0.01, 0.05, 20.0],
        ..Default::default()
    };
    let u = RotorInputs { speed_set: 20.0, load: [3.0, -2.0], ..Default::default() };
    let o = Rotor::new(p.clone()).unwrap().outputs(&u);
    assert!(o.wall_force > 0.0 && o.drive_torque != 0.0);
    // the same state under that torque as an input: no angular acceleration
    let torque_mode = RotorParams { drive_mode: models::rotor::DriveMode::Torque, ..p.clone() };
    let held = RotorInputs { torque: o.drive_torque, ..u };
    let dq = models::rotor::rhs(&torque_mode, &held, &p.q0);
    assert!(dq[5].abs() < 1e-9 * o.drive_torque.abs() / p.inertia, "theta'' = {}", dq[5]);
}
