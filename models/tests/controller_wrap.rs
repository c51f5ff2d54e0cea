//! Issue 17, item 1: the Hall pulses from a wrapped angle (docs/model.md, sensors: wrapped
//! angles). With `unwrap_theta` the controller resolves the whole turns of each step with
//! `omega`, so an angle wrapped to [0, 2π) or to (−π, π] gives the same edges, estimates, alarms
//! and orders as the unwrapped angle, and the unwrapped angle gives today's results bit for bit.

use std::f64::consts::{PI, TAU};

use models::controller::{Controller, ControllerInputs, ControllerOutputs, ControllerParams, SpeedEstimator};

/// Speed profile, Hz: 5 -> 35 Hz in 3 s (through the ±20 % band of 23 Hz), back to 5 Hz by 6 s.
fn f_of(t: f64) -> f64 {
    if t < 3.0 {
        5.0 + 10.0 * t
    } else {
        35.0 - 10.0 * (t - 3.0)
    }
}

/// Revolutions, the closed form of ∫ f.
fn revs(t: f64) -> f64 {
    if t < 3.0 {
        5.0 * t + 5.0 * t * t
    } else {
        let s = t - 3.0;
        60.0 + 35.0 * s - 5.0 * s * s
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Convention {
    Unwrapped,
    /// [0, 2π), as many encoders report it.
    ZeroTwoPi,
    /// (−π, π], as atan2 gives it.
    MinusPiPi,
}

fn wrap(theta: f64, c: Convention) -> f64 {
    match c {
        Convention::Unwrapped => theta,
        Convention::ZeroTwoPi => theta.rem_euclid(TAU),
        Convention::MinusPiPi => {
            let w = theta.rem_euclid(TAU);
            if w > PI {
                w - TAU
            } else {
                w
            }
        }
    }
}

const ALL: [Convention; 3] = [Convention::Unwrapped, Convention::ZeroTwoPi, Convention::MinusPiPi];

/// Runs the profile with communication step `h` (times accumulate as a master's do); `omega`
/// false leaves the speed input unconnected (0).
fn run(p: &ControllerParams, c: Convention, h: f64, omega: bool) -> Vec<ControllerOutputs> {
    let mut ctl = Controller::new(p.clone()).unwrap();
    let mut t = 0.0;
    let mut out = Vec::new();
    while t < 6.0 - 0.5 * h {
        let theta = TAU * revs(t) + 0.3;
        let u = ControllerInputs {
            theta: wrap(theta, c),
            omega: if omega { TAU * f_of(t) } else { 0.0 },
            x: 1e-3,
            ..Default::default()
        };
        t += h;
        ctl.advance(t, &u).unwrap();
        out.push(ctl.outputs());
    }
    out
}

fn params(est: SpeedEstimator, magnets: u32, unwrap: bool) -> ControllerParams {
    ControllerParams {
        f_res: [23.0, 0.0, 0.0, 0.0],
        estimator: est,
        magnets,
        unwrap_theta: unwrap,
        ..Default::default()
    }
}

#[test]
fn three_conventions_give_the_same_pulses_estimates_and_alarms() {
    let estimators = [
        SpeedEstimator::SampleCount,
        SpeedEstimator::EdgeTiming,
        SpeedEstimator::TrackSampleCount,
        SpeedEstimator::TrackEdgeTiming,
    ];
    for est in estimators {
        for magnets in [1, 4] {
            // 1 ms and Ts steps, and 20 ms: 4.4 rad per step at 35 Hz, more than π, resolved
            // because omega predicts it.
            for h in [0.001, 0.01, 0.02] {
                let today = run(&params(est, magnets, false), Convention::Unwrapped, h, true);
                assert!(today.iter().any(|o| o.alarm_resonance), "{est:?} {magnets} {h}: an alarm");
                assert!(today.last().unwrap().edges > 100 * i64::from(magnets));
                for c in ALL {
                    let rec = run(&params(est, magnets, true), c, h, true);
                    for (k, (a, b)) in today.iter().zip(&rec).enumerate() {
                        let what = format!("{est:?} magnets {magnets} h {h} {c:?} step {k}");
                        assert_eq!(
                            (a.edges, a.command, a.alarm, a.alarm_resonance, a.standstill),
                            (b.edges, b.command, b.alarm, b.alarm_resonance, b.standstill),
                            "{what}"
                        );
                        if c == Convention::Unwrapped || !est.edge_timed() {
                            // The resolved angle is the input itself (unwrapped), or the edges
                            // fall on the same samples (the sample-count estimators use only them).
                            assert_eq!(a, b, "{what}");
                        } else {
                            // Edge timing interpolates the crossing from the angle: the wrapped
                            // angle plus whole turns differs from the unwrapped one by rounding.
                            let tol = 1e-9 * a.omega_est.abs().max(1.0);
                            assert!((a.omega_est - b.omega_est).abs() <= tol, "{what}");
                            assert!((a.omega_reading - b.omega_reading).abs() <= tol, "{what}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn without_unwrap_a_wrapped_angle_never_raises_the_alarm() {
    // The symptom: one magnet, the angle wrapped to [0, 2π): the edge count
    // floor(θ/2π) is always 0, no pulse, no speed, no resonance alarm.
    let rec = run(&params(SpeedEstimator::SampleCount, 1, false), Convention::ZeroTwoPi, 0.001, true);
    assert!(rec.iter().all(|o| o.edges == 0 && !o.alarm_resonance && o.omega_est == 0.0));
    // With unwrap_theta the same input raises it.
    let rec = run(&params(SpeedEstimator::SampleCount, 1, true), Convention::ZeroTwoPi, 0.001, true);
    assert!(rec.iter().any(|o| o.alarm_resonance));
}

#[test]
fn the_limit_is_pi_per_step_beyond_what_omega_predicts() {
    let p = params(SpeedEstimator::SampleCount, 1, true);
    let truth = run(&params(SpeedEstimator::SampleCount, 1, false), Convention::Unwrapped, 0.001, true);
    // Omega unconnected (0): the prediction is "no motion". At 1 ms steps the shaft turns at
    // most 0.22 rad per step, well inside π: the wrapped angle is still resolved.
    let rec = run(&p, Convention::ZeroTwoPi, 0.001, false);
    let edges = |r: &[ControllerOutputs]| r.last().unwrap().edges;
    assert_eq!(edges(&rec), edges(&truth));
    // At 20 ms steps it turns up to 4.4 rad per step: beyond π the nearest turn is the wrong
    // one and turns are lost (the documented limit), while omega connected resolves them.
    let coarse = run(&params(SpeedEstimator::SampleCount, 1, false), Convention::Unwrapped, 0.02, true);
    let blind = run(&p, Convention::ZeroTwoPi, 0.02, false);
    assert!(edges(&blind) < edges(&coarse) - 10, "{} vs {}", edges(&blind), edges(&coarse));
    assert_eq!(edges(&run(&p, Convention::ZeroTwoPi, 0.02, true)), edges(&coarse));
}

#[test]
fn wild_angles_are_taken_as_they_are() {
    // ±1e300 with omega ±1e300 (issue 19's misuse, with the option on): whatever the turns
    // come out as, the count only grows and no estimate becomes NaN or negative.
    for omega in [0.0, 1e300, -1e300] {
        let mut c = Controller::new(params(SpeedEstimator::EdgeTiming, 4, true)).unwrap();
        let mut last = 0;
        for k in 0..8 {
            let theta = if k % 2 == 0 { 1e300 } else { -1e300 };
            let u = ControllerInputs { theta, omega, ..Default::default() };
            c.advance(0.01 * (k + 1) as f64, &u).unwrap();
            let o = c.outputs();
            assert!(o.omega_est.is_finite() && o.omega_est >= 0.0, "{o:?}");
            assert!(o.edges >= last);
            last = o.edges;
        }
    }
}
