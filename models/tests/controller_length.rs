//! Issue 17, item 4: the length law as a PID (docs/model.md, controller: length control): the
//! derivative on the radius estimate through its filter, the back-calculation anti-windup, and
//! today's PI bit for bit with the defaults. Expected values are the closed forms of the
//! recursions.

use models::params::Choice;
use std::f64::consts::TAU;

use models::controller::{
    AntiWindup, ControlMode, Controller, ControllerInputs, ControllerOutputs, ControllerParams,
};

const TS: f64 = 0.01;

/// 4 Hz (no resonance alarm; not standstill once two edges are seen), x = `r(t)`, Ts steps.
fn run(p: ControllerParams, n: usize, r: impl Fn(f64) -> f64) -> Vec<ControllerOutputs> {
    let mut c = Controller::new(p).unwrap();
    (0..n)
        .map(|i| {
            let t = i as f64 * TS;
            let u = ControllerInputs {
                x: r(t),
                theta: TAU * 4.0 * t + 0.3,
                omega: TAU * 4.0,
                ..Default::default()
            };
            c.advance(t + TS, &u).unwrap();
            c.outputs()
        })
        .collect()
}

fn length(kp: f64, ki: f64) -> ControllerParams {
    ControllerParams {
        mode: ControlMode::Length,
        kp,
        ki,
        length_ref: 2.5e-3,
        length_max: 1.74859e-3,
        ..Default::default()
    }
}

#[test]
fn without_a_derivative_and_with_the_clamp_it_is_todays_pi() {
    // The radius crosses the set point up and down and saturates the target both ways.
    let r = |t: f64| 2.5e-3 + 2e-3 * (0.7 * t).sin();
    let today = run(length(2.0, 0.2), 3000, r);
    let other = ControllerParams { td_filter: 0.3, tt: 7.0, ..length(2.0, 0.2) };
    assert_eq!(run(other, 3000, r), today);
    assert!(today.iter().any(|o| o.target == 1.74859e-3) && today.iter().any(|o| o.target == 0.0));
}

#[test]
fn the_derivative_on_the_radius_is_filtered_to_kd_times_its_rate() {
    // kp = ki = 0: the target is the derivative part alone. r grows at 1 mm/s from 1 mm;
    // kd = 0.5 s, filter 50 ms: D_k = kd ṙ (1 − a^k), a = Tf/(Tf + Ts), from the
    // first sample after standstill (which has no previous radius: D = 0).
    let (rdot, kd, tf) = (1e-3, 0.5, 0.05);
    let p = ControllerParams { kd, td_filter: tf, ..length(0.0, 0.0) };
    let rec = run(p, 600, |t| 1e-3 + rdot * t);
    let first = rec.iter().position(|o| !o.standstill).unwrap();
    assert!(rec[..=first].iter().all(|o| o.target == 0.0));
    let a = tf / (tf + TS);
    for (k, o) in rec[first..].iter().enumerate() {
        let expect = kd * rdot * (1.0 - a.powi(k as i32));
        assert!((o.target - expect).abs() < 1e-15, "sample {k}: {} vs {expect}", o.target);
    }
    // No filter (td_filter = 0): the plain backward difference, kd ṙ from the second sample.
    let p = ControllerParams { kd, td_filter: 0.0, ..length(0.0, 0.0) };
    let rec = run(p, 300, |t| 1e-3 + rdot * t);
    let first = rec.iter().position(|o| !o.standstill).unwrap();
    assert!(rec[first + 1..].iter().all(|o| (o.target - kd * rdot).abs() < 1e-15));
}

#[test]
fn back_calculation_keeps_the_integral_from_winding_up() {
    // r = 8 mm (e = 5.5 mm) for 20 s saturates the target (kp e = 2.75 mm > length_max); then
    // r = 4.5 mm (e = 2 mm). kp = 0.5, ki = 0.2 1/s, tt = 0.5 s.
    let (kp, ki, tt, lmax) = (0.5, 0.2, 0.5, 1.74859e-3);
    let r = |t: f64| if t < 20.0 { 8e-3 } else { 4.5e-3 };
    let back =
        run(ControllerParams { anti_windup: AntiWindup::BackCalculation, tt, ..length(kp, ki) }, 2500, r);
    let clamp = run(length(kp, ki), 2500, r);
    // Saturated, the integral settles where ki e + (lmax − kp e − I)/tt = 0:
    // I* = lmax − kp e + ki e tt = −0.45141 mm (a negative integral that cancels the excess).
    let e = 5.5e-3;
    let i_star = lmax - kp * e + ki * e * tt;
    assert!(back[1999].target == lmax && clamp[1999].target == lmax);
    // The sample at 20 s sees e = 2 mm: back-calculation leaves saturation at once,
    // kp e' + I* = 0.54859 mm; the clamped integral sits at lmax and holds the pins at lmax.
    let k = 2000;
    assert!((back[k].target - (kp * 2e-3 + i_star)).abs() < 1e-12, "{}", back[k].target);
    assert_eq!(clamp[k].target, lmax);
    // Then the integral grows again by ki e' Ts per sample while unsaturated.
    for j in k + 1..k + 50 {
        let d = back[j].target - back[j - 1].target;
        assert!((d - ki * 2e-3 * TS).abs() < 1e-15, "{d}");
    }
    assert!(back.iter().chain(&clamp).all(|o| (0.0..=lmax).contains(&o.target)));
}

#[test]
fn the_pid_is_reset_at_standstill_and_bad_values_are_refused() {
    let p = ControllerParams { kd: 0.5, anti_windup: AntiWindup::BackCalculation, ..length(1.0, 1.0) };
    let mut c = Controller::new(p.clone()).unwrap();
    for i in 0..400 {
        let t = i as f64 * TS;
        let u =
            ControllerInputs { x: 4e-3, theta: TAU * 4.0 * t + 0.3, omega: TAU * 4.0, ..Default::default() };
        c.advance(t + TS, &u).unwrap();
    }
    assert!(c.outputs().target > 0.0);
    // Stop: after the zero-speed timeout the target is 0 again.
    for i in 400..1200 {
        let t = i as f64 * TS;
        let u = ControllerInputs { x: 4e-3, theta: TAU * 16.0 + 0.3, ..Default::default() };
        c.advance(t + TS, &u).unwrap();
    }
    let o = c.outputs();
    assert!(o.standstill && o.target == 0.0);

    let name = |p: ControllerParams| Controller::new(p).unwrap_err().name;
    let d = ControllerParams::default;
    assert_eq!(name(ControllerParams { kd: -1.0, ..d() }), "kd");
    assert_eq!(name(ControllerParams { td_filter: f64::NAN, ..d() }), "td_filter");
    assert_eq!(name(ControllerParams { tt: 0.0, ..d() }), "tt");
    assert_eq!(AntiWindup::from_index(2).unwrap_err().name, "anti_windup");
}
