//! Signal conditioning of `models::controller` (issue 5, docs/model.md, sensors): Hall-pulse speed
//! quantisation and edge timing, zero speed, the probe model, seeded noise.

use std::f64::consts::TAU;

use models::controller::{
    Controller, ControllerInputs, ControllerOutputs, ControllerParams, ProbeParams, SpeedEstimator,
};

/// Run with constant communication step `h` (times accumulate as a master's do) up to `t_end`;
/// `input(t)` gives the inputs at the step start. Returns (t, outputs) after every step.
fn run(
    c: &mut Controller,
    h: f64,
    t_end: f64,
    input: impl Fn(f64) -> ControllerInputs,
) -> Vec<(f64, ControllerOutputs)> {
    let mut t = c.time();
    let mut out = Vec::new();
    while t < t_end - 0.5 * h {
        let u = input(t);
        t += h;
        c.advance(t, &u).unwrap();
        out.push((t, c.outputs()));
    }
    out
}

/// Constant speed `f` Hz, phase 0.3 rad (keeps edges off the sample instants), centred disc.
fn spin(f: f64) -> impl Fn(f64) -> ControllerInputs {
    move |t| ControllerInputs { theta: TAU * f * t + 0.3, omega: TAU * f, ..Default::default() }
}

/// One reading per new Hall edge (after the first edge, which only starts the timing).
fn readings(rec: &[(f64, ControllerOutputs)]) -> Vec<f64> {
    let mut last = 0;
    let mut r = Vec::new();
    for (_, o) in rec {
        if o.edges != last {
            assert_eq!(o.edges, last + 1, "one edge per sample at these speeds");
            if o.omega_reading > 0.0 {
                r.push(o.omega_reading / TAU);
            }
            last = o.edges;
        }
    }
    r
}

fn ctl(p: ControllerParams) -> Controller {
    Controller::new(p).unwrap()
}

#[test]
fn sample_count_at_23_hz_reads_20_or_25_hz() {
    let mut c = ctl(ControllerParams::default());
    let rec = run(&mut c, 0.01, 20.0, spin(23.0));
    let r = readings(&rec);
    assert!(r.len() > 450, "{} readings in 20 s at 23 Hz", r.len());
    // 100/23 = 4.35 samples per revolution: 4 or 5 samples counted, 1/(4 Ts) or 1/(5 Ts).
    for &f in &r {
        assert!((f - 25.0).abs() < 1e-9 || (f - 20.0).abs() < 1e-9, "reading {f} Hz");
    }
    // Mean count 4.348 = 4 + p: a fraction p = 0.348 of the readings are 20 Hz.
    let p20 = r.iter().filter(|&&f| f < 22.0).count() as f64 / r.len() as f64;
    assert!((p20 - (100.0 / 23.0 - 4.0)).abs() < 0.01, "fraction of 20 Hz readings {p20}");
    // The 5-point average is a mean of 20s and 25s.
    for (_, o) in rec.iter().skip(100) {
        let f = o.omega_est / TAU;
        assert!((20.0 - 1e-9..=25.0 + 1e-9).contains(&f), "average {f}");
    }
}

#[test]
fn edge_timing_removes_the_quantisation() {
    let p = ControllerParams { estimator: SpeedEstimator::EdgeTiming, ..Default::default() };
    let rec = run(&mut ctl(p), 0.01, 20.0, spin(23.0));
    let r = readings(&rec);
    assert!(r.len() > 450);
    for &f in &r {
        assert!((f - 23.0).abs() < 1e-9 * 23.0, "reading {f} Hz");
    }
    let (_, o) = rec.last().unwrap();
    assert!((o.omega_est / TAU - 23.0).abs() < 1e-9 * 23.0);
}

#[test]
fn quantisation_at_48_hz_and_with_four_magnets() {
    // 48 Hz: 2.08 samples per revolution -> 2 or 3 samples -> 50 or 33.3 Hz (docs/model.md, sensors).
    let r = readings(&run(&mut ctl(ControllerParams::default()), 0.01, 5.0, spin(48.0)));
    assert!(r.iter().all(|&f| (f - 50.0).abs() < 1e-9 || (f - 100.0 / 3.0).abs() < 1e-9), "{r:?}");
    assert!(r.iter().any(|&f| f > 40.0) && r.iter().any(|&f| f < 40.0));
    // 4 magnets at 23 Hz: 1.09 samples per pulse -> 1 or 2 samples -> 2π/(4 n Ts) = 25 or 12.5 Hz.
    let p = ControllerParams { magnets: 4, ..Default::default() };
    let rec = run(&mut ctl(p), 0.01, 5.0, spin(23.0));
    let mut seen = vec![];
    for (_, o) in &rec {
        let f = o.omega_reading / TAU;
        assert!(f == 0.0 || (f - 25.0).abs() < 1e-9 || (f - 12.5).abs() < 1e-9, "{f}");
        seen.push(f);
    }
    assert!(seen.contains(&25.0) || seen.iter().any(|f| (f - 25.0).abs() < 1e-9));
    assert!(seen.iter().any(|f| (f - 12.5).abs() < 1e-9));
    // Edges counted: 4 per revolution, 23 rev/s, over 5 s (± the first and last partial pulse).
    let edges = rec.last().unwrap().1.edges;
    assert!((edges - 460).abs() <= 1, "{edges}");
}

#[test]
fn same_results_at_common_instants_for_any_communication_step() {
    for est in [
        SpeedEstimator::SampleCount,
        SpeedEstimator::EdgeTiming,
        SpeedEstimator::TrackSampleCount,
        SpeedEstimator::TrackEdgeTiming,
    ] {
        let p = ControllerParams { estimator: est, ..Default::default() };
        // Steps that divide Ts, Ts itself, and longer ones (angle extrapolated, exact here).
        let recs: Vec<_> = [0.001, 0.0025, 0.005, 0.01, 0.03]
            .iter()
            .map(|&h| (h, run(&mut ctl(p.clone()), h, 6.0, spin(23.0))))
            .collect();
        // Common instants: multiples of 30 ms.
        let pick = |(h, rec): &(f64, Vec<(f64, ControllerOutputs)>), t: f64| {
            rec[(t / h).round() as usize - 1].1.clone()
        };
        for n in 1..200 {
            let t = n as f64 * 0.03;
            let a = pick(&recs[0], t);
            for r in &recs[1..] {
                let b = pick(r, t);
                assert_eq!(
                    (a.edges, a.command, a.alarm),
                    (b.edges, b.command, b.alarm),
                    "t = {t} h = {}",
                    r.0
                );
                match est {
                    SpeedEstimator::SampleCount | SpeedEstimator::TrackSampleCount => {
                        assert_eq!(a.omega_est, b.omega_est, "t = {t}")
                    }
                    SpeedEstimator::EdgeTiming | SpeedEstimator::TrackEdgeTiming => {
                        assert!((a.omega_est - b.omega_est).abs() <= 1e-9 * a.omega_est, "t = {t}")
                    }
                }
            }
        }
    }
}

#[test]
fn zero_speed_after_the_timeout_then_retract() {
    // 1 Hz (below the 2.229 Hz band) until t_s = 3.0 s, then the shaft stops. Crossings of
    // θ = 2π t + 0.3 through 2πj: t_j = j − 0.3/2π; the last before 3.0 s is j = 3,
    // t_3 = 2.95225 s, seen at the sample ceil(t_3 / Ts) = 296. With ω_min = 1 rad/s the timeout
    // is 2π s = 628.3 samples: the first sample past it is 296 + 629 = 925.
    let p = ControllerParams::default();
    let stop = |t: f64| {
        let tt = t.min(3.0);
        ControllerInputs {
            theta: TAU * tt + 0.3,
            omega: if t < 3.0 { TAU } else { 0.0 },
            ..Default::default()
        }
    };
    let t3 = 3.0 - 0.3 / TAU;
    let k_edge = (t3 / 0.01).ceil() as usize;
    assert_eq!(k_edge, 296);
    let rec = run(&mut ctl(p), 0.01, 12.0, stop);
    // With h = Ts the output after step n is the decision of sample n − 1.
    let sample = |k: usize| &rec[k].1;
    assert!((sample(924).omega_est / TAU - 1.0).abs() < 0.02, "still the last readings");
    assert_eq!(sample(924).command, -1, "retract order from the start (standstill) stands");
    assert!(!sample(924).standstill && !sample(924).alarm);
    assert_eq!(sample(925).omega_est, 0.0);
    assert!(sample(925).standstill);
    assert_eq!(sample(925).omega_reading, 0.0);
}

#[test]
fn probe_model_linear_saturating_and_offset() {
    // Rig geometry r0 = 2.75 mm, probes 1.75 mm from the nearest disc position: the + probe
    // reads 4.5 mm − x, the − probe 4.5 mm + x; both linear for |x| <= 1.5 mm.
    let probe = ProbeParams { enabled: true, ..Default::default() };
    let p = ControllerParams { gap: 2.75e-3, probe: probe.clone(), ..Default::default() };
    let at = |p: &ControllerParams, x: f64, y: f64| {
        let mut c = ctl(p.clone());
        c.advance(0.01, &ControllerInputs { x, y, ..Default::default() }).unwrap();
        c.outputs()
    };
    let o = at(&p, 1.0e-3, -0.5e-3);
    assert!((o.x_est - 1.0e-3).abs() < 1e-15 && (o.y_est + 0.5e-3).abs() < 1e-15);
    assert!((o.r_est - 1.0e-3f64.hypot(0.5e-3)).abs() < 1e-15);
    // x = 2.5 mm: the far probe would read 7 mm, saturates at 6: (6 − 2) / 2 = 2 mm.
    assert!((at(&p, 2.5e-3, 0.0).x_est - 2.0e-3).abs() < 1e-15);
    // Offset: the set is centred at (0.1 mm, 0.1 mm).
    let q = ControllerParams { probe: ProbeParams { offset: 0.1e-3, ..probe.clone() }, ..p.clone() };
    let o = at(&q, 1.0e-3, 0.0);
    assert!((o.x_est - 0.9e-3).abs() < 1e-15 && (o.y_est + 0.1e-3).abs() < 1e-15);
    // Appendix A gap 5 mm: centred, both read 6.75 mm -> both saturate at 6: estimate 0;
    // x = 3 mm: + reads 3.75, − saturates: (6 − 3.75) / 2 = 1.125 mm.
    let a = ControllerParams { probe, ..Default::default() };
    assert_eq!(at(&a, 0.0, 0.0).x_est, 0.0);
    assert!((at(&a, 3e-3, 0.0).x_est - 1.125e-3).abs() < 1e-15);
}

fn noisy(seed: u64) -> Vec<ControllerOutputs> {
    let probe = ProbeParams { enabled: true, noise: 2e-5, ..Default::default() };
    let p =
        ControllerParams { noise: 1e-4, speed_noise: 0.01, seed, gap: 2.75e-3, probe, ..Default::default() };
    run(&mut ctl(p), 0.01, 100.0, |t| ControllerInputs {
        x: 0.5e-3,
        theta: TAU * 23.0 * t + 0.3,
        omega: TAU * 23.0,
        ..Default::default()
    })
    .into_iter()
    .map(|(_, o)| o)
    .collect()
}

#[test]
fn seeded_noise_is_reproducible_and_has_the_set_spread() {
    let a = noisy(7);
    assert_eq!(a, noisy(7), "same seed, same run");
    let b = noisy(8);
    assert!(a.iter().zip(&b).filter(|(p, q)| p.x_est != q.x_est).count() > 9000, "another seed, another run");
    assert!(a.iter().zip(&b).any(|(p, q)| p.omega_est != q.omega_est));
    // Per axis: probe noise 2e-5 on each of two probes, halved difference -> 2e-5/√2; plus 1e-4.
    let sd = (1e-4f64.powi(2) + 2e-5f64.powi(2) / 2.0).sqrt();
    let n = a.len() as f64;
    for (xs, mean) in
        [(a.iter().map(|o| o.x_est).collect::<Vec<_>>(), 0.5e-3), (a.iter().map(|o| o.y_est).collect(), 0.0)]
    {
        let m = xs.iter().sum::<f64>() / n;
        let s = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!((m - mean).abs() < 5.0 * sd / n.sqrt(), "mean {m}");
        // The std dev of a sample std dev is about s/√(2n) = 0.7 %; allow 4 %.
        assert!((s / sd - 1.0).abs() < 0.04, "std dev {s} vs {sd}");
    }
    // Noise off: no randomness at all, whatever the seed.
    let quiet = |seed| {
        let p = ControllerParams { seed, ..Default::default() };
        run(&mut ctl(p), 0.01, 5.0, spin(23.0)).into_iter().map(|(_, o)| o).collect::<Vec<_>>()
    };
    assert_eq!(quiet(1), quiet(2));
}

#[test]
fn snapshot_by_clone_continues_identically() {
    let probe = ProbeParams { enabled: true, noise: 2e-5, ..Default::default() };
    let p = ControllerParams { noise: 1e-4, speed_noise: 0.01, probe, ..Default::default() };
    let mut c = ctl(p);
    run(&mut c, 0.01, 3.0, spin(23.0));
    let mut d = c.clone();
    let ra = run(&mut c, 0.01, 6.0, spin(23.0));
    let rb = run(&mut d, 0.01, 6.0, spin(23.0));
    assert_eq!(ra, rb);
}
