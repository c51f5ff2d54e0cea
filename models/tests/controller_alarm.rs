//! The alarm state machine of docs/model.md, controller (issue 5): speed through a resonance, radius through
//! 0.9 r₀, "already in: no action", retract at standstill, the AfterHold policy and length mode.

use models::params::Choice;
use std::f64::consts::TAU;

use models::controller::{
    ControlMode, Controller, ControllerInputs, ControllerOutputs, ControllerParams, RetractPolicy,
    SpeedEstimator,
};

const TS: f64 = 0.01;

fn ctl(p: ControllerParams) -> Controller {
    Controller::new(p).unwrap()
}

/// Speed profile of the resonance test, Hz: ramp 1 -> 4 Hz over 60 s, hold 10 s, ramp down to
/// 1 Hz over 30 s, then an abrupt stop at 100 s.
fn f_of(t: f64) -> f64 {
    if t < 60.0 {
        1.0 + 0.05 * t
    } else if t < 70.0 {
        4.0
    } else if t < 100.0 {
        4.0 - 0.1 * (t - 70.0)
    } else {
        0.0
    }
}

/// Revolutions N(t) = ∫ f (closed form, piecewise), θ = 2π N + 0.3.
fn revs(t: f64) -> f64 {
    let up = |t: f64| t + 0.025 * t * t;
    let n60 = up(60.0); // 150
    let down = |s: f64| 4.0 * s - 0.05 * s * s;
    if t < 60.0 {
        up(t)
    } else if t < 70.0 {
        n60 + 4.0 * (t - 60.0)
    } else if t < 100.0 {
        n60 + 40.0 + down(t - 70.0)
    } else {
        n60 + 40.0 + down(30.0)
    }
}

/// Instant where N(t) + 0.3/2π crosses the integer j (bisection on the closed form).
fn crossing(j: i64) -> f64 {
    let g = |t: f64| revs(t) + 0.3 / TAU - j as f64;
    let (mut lo, mut hi) = (0.0, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    hi
}

#[test]
fn speed_through_the_resonance_and_stop() {
    let p = ControllerParams::default(); // f_res = 2.229 Hz, band ±20 %, sample count, Ts = 10 ms
    let (f_lo, f_hi) = (0.8 * 2.2290, 1.2 * 2.2290);
    let mut c = ctl(p);
    let mut inserted = false;
    let mut insert_at: Option<f64> = None;
    let mut rec: Vec<(f64, ControllerOutputs)> = Vec::new();
    let n = 11_000; // 110 s
    for i in 0..n {
        let t = i as f64 * TS;
        // Emulated pins: "in" 2.8 s after the insert order, "out" once a retract order stands.
        let o = c.outputs();
        if o.command == 1 && insert_at.is_none() {
            insert_at = Some(t);
        }
        if o.command == -1 {
            insert_at = None;
            inserted = false;
        }
        if insert_at.is_some_and(|t0| t - t0 >= 2.8 - 1e-9) {
            inserted = true;
        }
        let u = ControllerInputs {
            theta: TAU * revs(t) + 0.3,
            omega: TAU * f_of(t),
            inserted,
            ..Default::default()
        };
        c.advance(t + TS, &u).unwrap();
        rec.push((t, c.outputs())); // decision of the sample at t (its inputs: exactly those at t)
    }

    // Crossing instants (from the closed form) and the sample each is seen at.
    let edges: Vec<f64> = (1..).map(crossing).take_while(|&t| t < 100.0).collect();
    // Each single reading is 1/(n Ts) with n Ts within one sample of the true interval P, so the
    // 5-point average at t lies between the means of 1/(P+Ts) and 1/(P−Ts) over the last 5
    // intervals seen. Where those bounds decide the alarm, the controller must agree.
    let mut decided = 0;
    for (t, o) in &rec {
        let seen: Vec<f64> = edges.iter().copied().filter(|&te| te <= *t - 1e-9).collect();
        if seen.len() < 7 || *t > 100.0 {
            continue;
        }
        let last = &seen[seen.len() - 6..];
        let (lo, hi) = last.windows(2).fold((0.0, 0.0), |(lo, hi), w| {
            let pp = w[1] - w[0];
            (lo + 0.2 / (pp + TS), hi + 0.2 / (pp - TS))
        });
        if hi < f_lo || lo > f_hi {
            assert!(!o.alarm_resonance, "t = {t}: bounds [{lo}, {hi}] Hz");
            decided += 1;
        } else if lo >= f_lo && hi <= f_hi {
            assert!(o.alarm_resonance, "t = {t}: bounds [{lo}, {hi}] Hz");
            decided += 1;
        }
        assert!(!o.alarm_position);
    }
    assert!(decided > 8000, "the bounds decide most samples ({decided} of 10000)");

    // Orders: retract at the start (standstill: no reading yet), insert at the first alarm
    // (pins out), then no action while the pins are in (past the band, back through it while
    // slowing down), retract at standstill after the stop.
    assert_eq!(rec[0].1.command, -1);
    let on = rec.iter().position(|(_, o)| o.alarm).unwrap();
    assert!(rec[..on].iter().all(|(_, o)| o.command == -1));
    assert_eq!(rec[on].1.command, 1, "insert at the first alarm sample");
    // The first alarm comes near 80 % of the resonance speed (the seed's second experiment):
    // no earlier than the quantisation allows, no later than ~6 revolutions of lag.
    let t_on = rec[on].0;
    let f_on = f_of(t_on);
    assert!(
        f_on >= f_lo * (1.0 - TS * f_lo) && f_on <= f_lo * (1.0 + TS * f_lo) + 0.05 * 6.0 / f_lo,
        "{f_on}"
    );
    // Near a band edge the quantised average may flicker; look for "off" well inside the band
    // (t > 30 s, 2.5 Hz) and for "again" after the top speed (t > 60 s).
    let off = rec.iter().position(|(t, o)| *t > 30.0 && !o.alarm).unwrap();
    assert!(f_of(rec[off].0) >= f_hi * (1.0 - TS * f_hi), "alarm off past the upper band edge");
    let again = rec.iter().position(|(t, o)| *t > 60.0 && o.alarm).unwrap();
    assert!((70.0..100.0).contains(&rec[again].0), "alarm again while slowing down");
    assert!(rec[again].1.alarm_resonance && rec[again].1.command == 1);
    let stop = on + rec[on..].iter().position(|(_, o)| o.command == -1).unwrap();
    assert!(rec[stop].0 > 100.0, "no retract before the stop");

    // Standstill: the last crossing is seen at sample ceil(t_J/Ts); 2π/ω_min = 6.283 s later
    // (first sample past it: +629) the estimate drops to 0 and the retract order follows.
    let k_last = (edges.last().unwrap() / TS).ceil() as usize;
    assert_eq!(stop, k_last + 629);
    assert_eq!(rec[stop].1.omega_est, 0.0);
    assert!(rec[stop - 1].1.omega_est > 0.0);
}

/// Constant 4 Hz (outside the band) with the radius ramped through 0.9 r₀ = 4.5 mm at 5.003 s.
fn radius_ramp(h: f64, inserted: bool) -> Vec<(f64, ControllerOutputs)> {
    let mut c = ctl(ControllerParams::default());
    let mut out = vec![];
    let mut t = 0.0;
    while t < 8.0 {
        let r = 4.0e-3 + 1e-4 * (t - 0.003);
        let (s, co) = 30f64.to_radians().sin_cos();
        let u =
            ControllerInputs { x: r * co, y: r * s, theta: TAU * 4.0 * t + 0.3, omega: TAU * 4.0, inserted };
        t += h;
        c.advance(t, &u).unwrap();
        out.push((t, c.outputs()));
    }
    out
}

#[test]
fn radius_through_0_9_r0() {
    for h in [0.001, 0.005, 0.01] {
        let rec = radius_ramp(h, false);
        // The sample at 5.01 s is the first with r >= 4.5 mm; it is visible at the first
        // communication point after it.
        let first = rec.iter().find(|(_, o)| o.alarm_position).unwrap();
        assert!((first.0 - (5.01 + h)).abs() < 1e-9, "h = {h}: first at {}", first.0);
        assert!(first.1.alarm && !first.1.alarm_resonance);
        assert_eq!(first.1.command, 1, "pins out: insert");
        assert!(rec.iter().filter(|(t, _)| *t < 5.0).all(|(_, o)| !o.alarm && o.command == -1));
        assert!(rec.iter().filter(|(t, _)| *t > 5.02).all(|(_, o)| o.alarm_position));
    }
    // Already in: the alarm rises, the order does not change.
    let rec = radius_ramp(0.01, true);
    assert!(rec.iter().any(|(_, o)| o.alarm_position));
    assert!(rec.iter().all(|(_, o)| o.command == -1));
}

#[test]
fn command_is_zero_before_the_first_sample() {
    let c = ctl(ControllerParams::default());
    assert_eq!(c.outputs().command, 0);
}

/// 10 Hz (in the alarm band of f_res = 10 Hz) until 2 s, then `f2`; edge timing; emulated pins
/// "in" 0.5 s after an insert order.
fn speed_step(policy: RetractPolicy, f2: f64) -> Vec<(f64, ControllerOutputs)> {
    let p = ControllerParams {
        f_res: [10.0, 0.0, 0.0, 0.0],
        estimator: SpeedEstimator::EdgeTiming,
        retract_policy: policy,
        hold_time: 1.0,
        hysteresis: 0.05,
        ..Default::default()
    };
    let mut c = ctl(p);
    let mut rec = vec![];
    let mut since: Option<f64> = None;
    for i in 0..800 {
        let t = i as f64 * TS;
        let o = c.outputs();
        since = if o.command == 1 { since.or(Some(t)) } else { None };
        let inserted = since.is_some_and(|t0| t - t0 >= 0.5);
        let revs = if t < 2.0 { 10.0 * t } else { 20.0 + f2 * (t - 2.0) };
        let omega = TAU * if t < 2.0 { 10.0 } else { f2 };
        let u = ControllerInputs { theta: TAU * revs + 0.1, omega, inserted, ..Default::default() };
        c.advance(t + TS, &u).unwrap();
        rec.push((t, c.outputs()));
    }
    rec
}

#[test]
fn after_hold_retracts_once_clear_for_the_hold_time() {
    // Crossings after the step to 20 Hz: t_j = 2 + (j − 20 − 0.1/2π)/20 -> 2.0492, 2.0992 s.
    // Edge-timed readings: 10 Hz before; 1/(2.0492 − 1.9984) = 19.69 Hz; then 20 Hz. The mean
    // of the last 5 after the second one is (3·10 + 19.69 + 20)/5 = 13.94 Hz > 12.5 Hz
    // (band + hysteresis), after the first 11.94 Hz (still in the band): clear from the sample
    // at 2.10 s, retract 1.0 s later, at the sample at 3.10 s.
    let rec = speed_step(RetractPolicy::AfterHold, 20.0);
    let ins = rec.iter().position(|(_, o)| o.command == 1).unwrap();
    assert!(rec[ins].0 < 0.5, "insert at the first readings");
    let clear = rec.iter().position(|(t, o)| *t > 2.0 && !o.alarm).unwrap();
    assert!((rec[clear].0 - 2.10).abs() < 1e-9, "alarm clear at {}", rec[clear].0);
    let ret = ins + rec[ins..].iter().position(|(_, o)| o.command == -1).unwrap();
    assert!((rec[ret].0 - 3.10).abs() < 1e-9, "retract at {}", rec[ret].0);
    assert!(rec[ins..ret].iter().all(|(_, o)| o.command == 1));

    // Inside the hysteresis (12.3 Hz: out of the ±20 % band, within band + 5 %): never clear.
    let rec = speed_step(RetractPolicy::AfterHold, 12.3);
    assert!(!rec.last().unwrap().1.alarm, "out of the band");
    assert!(rec[ins..].iter().all(|(_, o)| o.command == 1), "no retract inside the hysteresis");
    // The seed's policy keeps the pins in.
    let rec = speed_step(RetractPolicy::Standstill, 20.0);
    assert!(rec[ins..].iter().all(|(_, o)| o.command == 1));
}

#[test]
fn length_mode_pi_law() {
    // 4 Hz (no resonance alarm, not standstill once two edges are seen); r = 3.5 mm constant:
    // e = r − length_ref = 1 mm. Per sample the integral grows by ki·e·Ts = 2e-6 m; the target is
    // kp·e + integral, clipped to [0, length_max].
    let p = ControllerParams {
        mode: ControlMode::Length,
        kp: 0.5,
        ki: 0.2,
        length_ref: 2.5e-3,
        length_max: 1.74859e-3,
        ..Default::default()
    };
    let mut c = ctl(p);
    let mut rec = vec![];
    for i in 0..2000 {
        let t = i as f64 * TS;
        let x = if i < 1200 { 3.5e-3 } else { 2.0e-3 };
        let u = ControllerInputs { x, theta: TAU * 4.0 * t + 0.3, omega: TAU * 4.0, ..Default::default() };
        c.advance(t + TS, &u).unwrap();
        rec.push(c.outputs());
    }
    let first = rec.iter().position(|o| !o.standstill).unwrap();
    assert!(rec[..first].iter().all(|o| o.target == 0.0), "0 at standstill");
    assert!((rec[first].target - (0.5e-3 + 2e-6)).abs() < 1e-15);
    for j in 1..600 {
        let d = rec[first + j].target - rec[first + j - 1].target;
        assert!((d - 2e-6).abs() < 1e-15, "slope at sample {j}: {d}");
    }
    // Saturated at length_max; the integral is clamped there too (anti-windup).
    let sat = rec.iter().position(|o| o.target >= 1.74859e-3).unwrap();
    // kp·e + j·2e-6 >= 1.74859e-3 -> j >= 624.3 -> the 625th sample after standstill ends.
    assert_eq!(sat, first + 624);
    // At 12 s, e = −0.5 mm: target = −0.25 mm + integral (at its clamp 1.74859 mm) − 1e-6 per sample.
    let k = 1200;
    assert!((rec[k].target - (1.74859e-3 - 0.25e-3 - 1e-6)).abs() < 1e-15);
    assert!((rec[k + 1].target - rec[k].target + 1e-6).abs() < 1e-15);
    assert!(rec.iter().all(|o| o.target >= 0.0 && o.target <= 1.74859e-3));
}

#[test]
fn bad_values_are_refused_with_their_names() {
    let name = |p: ControllerParams| Controller::new(p).unwrap_err().name;
    let d = ControllerParams::default;
    assert_eq!(name(ControllerParams { f_res: [2.0, -1.0, 0.0, 0.0], ..d() }), "f_res[2]");
    assert_eq!(name(ControllerParams { band: 1.5, ..d() }), "band");
    assert_eq!(name(ControllerParams { gap: 0.0, ..d() }), "gap");
    assert_eq!(name(ControllerParams { pos_ratio: f64::NAN, ..d() }), "pos_ratio");
    assert_eq!(name(ControllerParams { omega_min: 0.0, ..d() }), "omega_min");
    assert_eq!(name(ControllerParams { ts: -0.01, ..d() }), "Ts");
    assert_eq!(name(ControllerParams { avg_len: 0, ..d() }), "avg_len");
    assert_eq!(name(ControllerParams { magnets: 0, ..d() }), "magnets");
    assert_eq!(name(ControllerParams { noise: -1.0, ..d() }), "noise");
    assert_eq!(name(ControllerParams { hold_time: -1.0, ..d() }), "hold_time");
    assert!(RetractPolicy::from_index(2).is_err() && ControlMode::from_index(-1).is_err());
    assert_eq!(RetractPolicy::from_index(2).unwrap_err().name, "retract_policy");
    assert_eq!(ControlMode::from_index(5).unwrap_err().name, "mode");
    let mut c = ctl(d());
    let u = ControllerInputs { x: f64::NAN, ..Default::default() };
    assert_eq!(c.advance(0.01, &u).unwrap_err().name, "x");
    assert_eq!(c.outputs().command, 0, "a refused step changes nothing");
}
