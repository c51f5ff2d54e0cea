//! Issue 17, item 2: the tracking filter on the pulse times (`estimator` 2 and 3,
//! docs/model.md, sensors: tracking filter) against the moving average of the readings, on the
//! rig's controller (23 Hz, ±20 %, one magnet, Ts = 10 ms). Measured over N seeded runs, each with
//! its own noise stream and its own shaft phase (so the quantisation falls differently):
//! * the estimation delay at the band edge on a resonance ramp (15 Hz/s from 5 Hz, the rig's
//!   run-up: 94 rad/s²): first resonance alarm minus the instant the true speed reaches
//!   0.8 · 23 Hz;
//! * false alarms at a constant 0.75 · 23 Hz for 10 s (just below the band): runs with any
//!   resonance alarm, and alarm onsets per second;
//! * false alarms after a ramp that stops at 0.75 · 23 Hz (a filter that extrapolates would
//!   overshoot into the band).
//!
//! The numbers are printed (`--nocapture`) and quoted in docs/model.md.

use std::f64::consts::TAU;

use models::controller::{Controller, ControllerInputs, ControllerParams, SpeedEstimator, SplitMix64};

const F_RES: f64 = 23.0;
const RUNS: u64 = 100;
/// The resonance ramp: 5 Hz + 15 Hz/s.
const F0: f64 = 5.0;
const RATE: f64 = 15.0;

fn rig(est: SpeedEstimator, speed_noise: f64, seed: u64) -> ControllerParams {
    ControllerParams {
        f_res: [F_RES, 75.0, 0.0, 0.0],
        gap: 2.75e-3,
        estimator: est,
        speed_noise,
        seed,
        ..Default::default()
    }
}

/// Alarm flags after each 1 ms step of a run at `revs(t)` revolutions, as (t, alarm.resonance).
fn run(
    p: &ControllerParams,
    phase: f64,
    t_end: f64,
    revs: impl Fn(f64) -> f64,
    freq: impl Fn(f64) -> f64,
) -> Vec<(f64, bool)> {
    let mut c = Controller::new(p.clone()).unwrap();
    let h = 1e-3;
    let n = (t_end / h).round() as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 * h;
            let u =
                ControllerInputs { theta: TAU * revs(t) + phase, omega: TAU * freq(t), ..Default::default() };
            c.advance((i + 1) as f64 * h, &u).unwrap();
            ((i + 1) as f64 * h, c.outputs().alarm_resonance)
        })
        .collect()
}

#[derive(Debug)]
struct Score {
    /// Mean and range of the delay at the band edge, s.
    delay: f64,
    delay_min: f64,
    delay_max: f64,
    /// Runs at 0.75 f_res with any alarm, and alarm onsets per second.
    false_runs: u64,
    false_rate: f64,
    /// Runs of the ramp that stops at 0.75 f_res with any alarm.
    hold_runs: u64,
}

fn score(est: SpeedEstimator, speed_noise: f64, q: Option<f64>) -> Score {
    let p = |seed| {
        let mut p = rig(est, speed_noise, seed);
        if let Some(q) = q {
            p.track_q = q;
        }
        p
    };
    let t_edge = (0.8 * F_RES - F0) / RATE;
    let f_low = 0.75 * F_RES;
    let t_hold = (f_low - F0) / RATE;
    let hold_revs = move |t: f64| {
        let s = t.min(t_hold);
        F0 * s + 0.5 * RATE * s * s + f_low * (t - s)
    };
    let hold_freq = move |t: f64| if t < t_hold { F0 + RATE * t } else { f_low };
    let (mut delays, mut false_runs, mut onsets, mut hold_runs) = (vec![], 0, 0, 0);
    for seed in 0..RUNS {
        let phase = TAU * SplitMix64::new(1000 + seed).uniform();
        let ramp = run(&p(seed), phase, 2.0, |t| F0 * t + 0.5 * RATE * t * t, |t| F0 + RATE * t);
        let first = ramp.iter().find(|r| r.1).expect("the ramp raises the alarm").0;
        delays.push(first - t_edge);
        let flat = run(&p(seed + 5000), phase, 10.0, |t| f_low * t, |_| f_low);
        let after: Vec<bool> = flat.iter().filter(|r| r.0 > 0.5).map(|r| r.1).collect();
        false_runs += u64::from(after.iter().any(|&b| b));
        onsets += after.windows(2).filter(|w| w[1] && !w[0]).count() + usize::from(after[0]);
        hold_runs += u64::from(run(&p(seed + 9000), phase, 4.0, hold_revs, hold_freq).iter().any(|r| r.1));
    }
    let n = delays.len() as f64;
    Score {
        delay: delays.iter().sum::<f64>() / n,
        delay_min: delays.iter().copied().fold(f64::INFINITY, f64::min),
        delay_max: delays.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        false_runs,
        false_rate: onsets as f64 / (RUNS as f64 * 9.5),
        hold_runs,
    }
}

fn show(name: &str, noise: f64, s: &Score) {
    eprintln!(
        "{name:<28} speed_noise {noise:<4}: delay {:.3} s [{:.3}, {:.3}], false alarms {}/{RUNS} runs ({:.3}/s), after a stopped ramp {}/{RUNS}",
        s.delay, s.delay_min, s.delay_max, s.false_runs, s.false_rate, s.hold_runs
    );
}

#[test]
fn the_tracking_filter_against_the_moving_average() {
    use SpeedEstimator::*;
    // Quantisation only (the rig's 10 ms samples): the filter, which knows the time stamps are
    // quantised, needs a third less time to see the band edge; neither raises a false alarm.
    let ma = score(SampleCount, 0.0, None);
    let kf = score(TrackSampleCount, 0.0, None);
    show("moving average (0)", 0.0, &ma);
    show("tracking filter (2)", 0.0, &kf);
    assert!(kf.delay < 0.8 * ma.delay, "{kf:?} vs {ma:?}");
    assert_eq!((ma.false_runs, kf.false_runs, ma.hold_runs, kf.hold_runs), (0, 0, 0, 0));

    // 5 % noise on each reading (the same draws for both: the filter sees the intervals the
    // average sees). Default q: the same delay as the average, fewer false alarms.
    let ma = score(SampleCount, 0.05, None);
    let kf = score(TrackSampleCount, 0.05, None);
    show("moving average (0)", 0.05, &ma);
    show("tracking filter (2)", 0.05, &kf);
    assert!(kf.delay < ma.delay + 0.005, "{kf:?} vs {ma:?}");
    assert!(kf.false_runs < ma.false_runs && kf.false_rate < ma.false_rate, "{kf:?} vs {ma:?}");
    assert!(kf.hold_runs <= ma.hold_runs, "{kf:?} vs {ma:?}");
    // q trades the two: a quieter filter (q = 100) raises a fifth of the false alarms, later.
    let slow = score(TrackSampleCount, 0.05, Some(100.0));
    show("tracking filter (2), q = 100", 0.05, &slow);
    assert!(slow.false_runs * 3 < ma.false_runs && slow.delay > kf.delay);

    // Edge-timed pulses (no quantisation), 5 % white noise on each reading: there the filter is
    // an exponential smoother of the same readings, on the same trade-off curve as the average:
    // q = 200 sees the edge sooner and raises more false alarms, q = 50 the other way round.
    let ma = score(EdgeTiming, 0.05, None);
    let fast = score(TrackEdgeTiming, 0.05, None);
    let quiet = score(TrackEdgeTiming, 0.05, Some(50.0));
    show("moving average (1)", 0.05, &ma);
    show("tracking filter (3)", 0.05, &fast);
    show("tracking filter (3), q = 50", 0.05, &quiet);
    assert!(fast.delay < ma.delay && fast.false_runs > ma.false_runs, "{fast:?} vs {ma:?}");
    assert!(quiet.delay > ma.delay && quiet.false_runs < ma.false_runs, "{quiet:?} vs {ma:?}");
}

#[test]
fn the_filter_follows_a_constant_speed_exactly_and_is_reset_at_standstill() {
    // Edge timing at a constant 23 Hz: every interval is exact, the filter converges to it.
    let p = rig(SpeedEstimator::TrackEdgeTiming, 0.0, 0);
    let mut c = Controller::new(p).unwrap();
    for i in 0..3000 {
        let t = i as f64 * 1e-3;
        let theta = if t < 2.0 { TAU * F_RES * t + 0.3 } else { TAU * F_RES * 2.0 + 0.3 };
        let omega = if t < 2.0 { TAU * F_RES } else { 0.0 };
        c.advance((i + 1) as f64 * 1e-3, &ControllerInputs { theta, omega, ..Default::default() }).unwrap();
        let o = c.outputs();
        if (1.0..2.0).contains(&t) {
            assert!((o.omega_est / TAU - F_RES).abs() < 1e-9 * F_RES, "{} Hz at {t}", o.omega_est / TAU);
        }
    }
    // Stopped at 2 s: after the zero-speed timeout (2π/omega_min = 6.3 s) the estimate is 0.
    let mut last = c.outputs();
    for i in 3000..9000 {
        let theta = TAU * F_RES * 2.0 + 0.3;
        c.advance((i + 1) as f64 * 1e-3, &ControllerInputs { theta, ..Default::default() }).unwrap();
        last = c.outputs();
    }
    assert!(last.standstill && last.omega_est == 0.0);
}

#[test]
fn bad_filter_values_are_refused() {
    let p = ControllerParams { track_q: 0.0, ..Default::default() };
    assert_eq!(Controller::new(p).unwrap_err().name, "track.q");
    let p = ControllerParams { track_q: f64::NAN, ..Default::default() };
    assert_eq!(Controller::new(p).unwrap_err().name, "track.q");
}

/// The trade-off curve of q (not run by default: `-- --ignored --nocapture`).
#[test]
#[ignore]
fn scan_edge_timing() {
    for q in [30.0, 50.0, 70.0, 100.0, 150.0] {
        let kf = score(SpeedEstimator::TrackEdgeTiming, 0.05, Some(q));
        show(&format!("tracking filter (3), q = {q}"), 0.05, &kf);
    }
    for q in [50.0, 100.0, 200.0, 400.0] {
        let kf = score(SpeedEstimator::TrackSampleCount, 0.0, Some(q));
        show(&format!("tracking filter (2), q = {q}"), 0.0, &kf);
    }
}
