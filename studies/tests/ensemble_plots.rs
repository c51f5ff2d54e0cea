//! The ensemble plots on synthetic master tables: each SVG is well formed and holds one series
//! per grid point (or event, or parameter), and the numbers it shows are those of the data.

use master::statistics::event_stats;
use std::path::{Path, PathBuf};
use studies::ensemble_plots as ep;
use studies::runner::Divergence;
use studies::Layout;

mod svg;
use svg::Svg;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Keeps a copy of the plots to look at (STUDIES_PLOT_DIR=/some/dir cargo test ...).
fn keep(figs: &[studies::plots::Figure]) {
    if let Ok(dir) = std::env::var("STUDIES_PLOT_DIR") {
        for f in figs {
            std::fs::copy(&f.path, Path::new(&dir).join(f.path.file_name().unwrap())).unwrap();
        }
    }
}

const STAT_HEADER: &str = "output,n,mean,std,min,p05,p50,p95,max,mean_lo,mean_hi,p,p_lo,p_hi";

/// An event row of statistics.csv with the master's own Wilson interval.
fn event_row(grid: &str, output: &str, hits: usize, n: usize) -> String {
    let e = event_stats(hits, n).unwrap();
    format!("{grid}{output},{n},,,,,,,,,,{},{},{}\n", e.p, e.p_lo, e.p_hi)
}

fn value_row(grid: &str, output: &str) -> String {
    format!("{grid}{output},20,1.5,0.2,1,1.1,1.5,1.9,2,1.4,1.6,,,\n")
}

#[test]
fn constant_outputs_are_the_same_value_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = format!("rotor.drive.torque,{STAT_HEADER}\n");
    for torque in ["0.03", "0.05"] {
        csv += &value_row(&format!("{torque},"), "metric:final_speed_ratio");
        csv += &format!("{torque},metric:lost_steps,20,0,0,0,0,0,0,0,0,0,,,\n");
        // Constant at each point, but not the same at both.
        csv += &format!("{torque},metric:pins_inserted_at,20,{torque},0,{torque},{torque},{torque},{torque},{torque},{torque},{torque},,,\n");
        csv += &event_row(&format!("{torque},"), "metric:full_rub", 0, 20);
    }
    let st = studies::ensemble_report::Csv::read(&write(dir.path(), "statistics.csv", &csv)).unwrap();
    assert_eq!(ep::constant_outputs(&st), [("metric:lost_steps".to_string(), "0".to_string())]);
    let (events, values) = ep::outputs_of(&st);
    assert_eq!(events, ["metric:full_rub"]);
    assert_eq!(values, ["metric:final_speed_ratio", "metric:lost_steps", "metric:pins_inserted_at"]);
    assert_eq!(ep::grid_of(&st), ["rotor.drive.torque"]);
}

#[test]
fn probability_vs_draws_one_band_and_line_per_group() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = format!("rotor.drive.torque,rotor.pin.count,{STAT_HEADER}\n");
    for count in ["4", "8"] {
        for (k, torque) in ["0.03", "0.05", "0.07"].iter().enumerate() {
            let g = format!("{torque},{count},");
            csv += &event_row(&g, "final:pins.inserted", 20, 20);
            let hits = if count == "4" { 4 + 6 * k } else { 2 + 5 * k };
            csv += &event_row(&g, "metric:passed_resonance", hits, 20);
            csv += &value_row(&g, "metric:final_speed_ratio");
            csv += &event_row(&g, "metric:backward_whirl", 0, 20);
        }
    }
    let st = write(dir.path(), "statistics.csv", &csv);
    let figs = ep::probability_vs(&st, &dir.path().join("plots")).unwrap();
    // One chart per event, the rotor metrics first.
    let names: Vec<String> =
        figs.iter().map(|f| f.path.file_name().unwrap().to_string_lossy().into()).collect();
    assert_eq!(
        names,
        [
            "probability-passed_resonance-vs-rotor.drive.torque.svg",
            "probability-backward_whirl-vs-rotor.drive.torque.svg",
            "probability-final_pins.inserted-vs-rotor.drive.torque.svg",
        ]
    );
    for f in &figs {
        let svg = Svg::read(&f.path);
        // Per value of rotor.pin.count: a Wilson band, a line, a marker per torque.
        assert_eq!(svg.count("polygon"), 2, "{}", f.path.display());
        assert_eq!(svg.curves(), [3, 3], "{}", f.path.display());
        // Group 4 has circles, group 8 squares (three dots and a legend key each).
        assert_eq!(svg.count("circle"), 4, "{}", f.path.display());
        assert_eq!(svg.markers("rect", "#FF7F0E").len(), 4 + 1, "and the key's band");
        svg.assert_has(["rotor.drive.torque", "rotor.pin.count", "4", "8", "95 % Wilson"]);
        svg.assert_legend_outside(&["rotor.pin.count", "4", "8"]);
    }
    keep(&figs);
}

/// Writes `csv` as `dir/statistics.csv` and plots it; asserts that it makes one chart, `name`,
/// and returns it, read.
fn one_probability_chart(dir: &Path, csv: &str, name: &str) -> (Vec<studies::plots::Figure>, Svg) {
    let st = write(dir, "statistics.csv", csv);
    let figs = ep::probability_vs(&st, dir).unwrap();
    assert_eq!(figs.len(), 1);
    assert!(figs[0].path.ends_with(name));
    let svg = Svg::read(&figs[0].path);
    (figs, svg)
}

#[test]
fn probability_at_named_points_draws_intervals_not_lines() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = format!("point,{STAT_HEADER}\n");
    for (k, point) in ["elastic-pins", "e07-pins", "no-pins"].iter().enumerate() {
        csv += &event_row(&format!("{point},"), "metric:passed_resonance", 6 * k, 20);
    }
    let (figs, svg) = one_probability_chart(dir.path(), &csv, "probability-passed_resonance-vs-point.svg");
    assert_eq!(svg.count("polygon"), 0, "no band across named points");
    assert_eq!(svg.count("circle"), 3 + 1, "a dot per point, and the key's");
    // A bar per point (3 px) and no line joining them.
    assert_eq!(svg.count_with("polyline", "stroke-width", "3"), 3);
    svg.assert_has(["elastic-pins", "e07-pins", "no-pins", "95 % Wilson interval"]);
    svg.assert_legend_outside(&["P, 95 % Wilson interval (bar)"]);
    keep(&figs);
}

#[test]
fn probability_without_a_grid_is_one_chart_of_every_event() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = format!("{STAT_HEADER}\n");
    csv += &event_row("", "metric:passed_resonance", 13, 40);
    csv += &value_row("", "metric:final_speed_ratio");
    csv += &event_row("", "metric:wall_contact", 40, 40);
    csv += &event_row("", "metric:backward_whirl", 1, 40);
    let (figs, svg) = one_probability_chart(dir.path(), &csv, "probabilities.svg");
    assert_eq!(svg.count("circle"), 3, "one dot per event");
    let e = event_stats(13, 40).unwrap();
    assert!(svg.has(&format!("{:.3} [{:.3}, {:.3}], n = 40", e.p, e.p_lo, e.p_hi)), "{:?}", svg.texts);
    svg.assert_has(["passed_resonance", "wall_contact", "backward_whirl"]);
    assert!(!svg.has("final_speed_ratio"), "a number is not an event");
    keep(&figs);
}

/// A sweep.csv of `points` torques x `runs` cases: `metric:passed_resonance` is 1 for cases
/// whose index within the point is divisible by (point + 2); case 3 failed (no outcomes).
fn sweep_csv(dir: &Path, points: usize, runs: usize) -> PathBuf {
    let mut csv = "case,name,status,end_time,steps,rotor.drive.torque,rotor.x0,final:rotor.x,\
                   metric:passed_resonance,metric:final_speed_ratio,metric:pin_impacts,error\n"
        .to_string();
    for p in 0..points {
        let torque = 0.03 + 0.01 * p as f64;
        for j in 0..runs {
            let k = p * runs + j;
            let name = format!("\"rotor.drive.torque={torque},sample={j}\"");
            let x0 = 1e-12 * (j as f64 / runs as f64 - 0.5);
            if k == 3 {
                csv += &format!("{k},{name},failed,1.5,1500,{torque},{x0},,,,,step failed\n");
                continue;
            }
            // Events as the master writes them (`true`/`false`), and as 0/1 at point 0.
            let hit = j % (p + 2) == 0;
            let hit = if p == 0 { u8::from(hit).to_string() } else { hit.to_string() };
            let speed = torque * 50.0 + (j as f64 * 0.37).sin();
            csv += &format!(
                "{k},{name},completed,8,8000,{torque},{x0},0.001,{hit},{speed},{},\n",
                50 + (j + p) % 7
            );
        }
    }
    write(dir, "sweep.csv", &csv)
}

/// Hits of `metric:passed_resonance` at point `p` as sweep_csv writes them (case 3 left out).
fn hits_of(p: usize, runs: usize) -> Vec<bool> {
    (0..runs).filter(|j| p * runs + j != 3).map(|j| j % (p + 2) == 0).collect()
}

#[test]
fn ecdf_has_one_curve_per_grid_point() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_csv(dir.path(), 3, 25);
    let grid = vec!["rotor.drive.torque".to_string()];
    // A constant output draws nothing.
    let constant = ep::ecdf(&sweep, &grid, &["final:rotor.x".to_string()], dir.path()).unwrap();
    assert!(constant.is_empty());
    let metrics: Vec<String> = ["metric:final_speed_ratio", "metric:pin_impacts", "metric:absent"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let figs = ep::ecdf(&sweep, &grid, &metrics, dir.path()).unwrap();
    assert_eq!(figs.len(), 2, "an output not in the table is skipped");
    for f in &figs {
        let svg = Svg::read(&f.path);
        assert_eq!(svg.curves().len(), 3, "{}: one ECDF per grid point", f.path.display());
        // The failed case is not counted.
        svg.assert_has(["0.03 (n = 24)", "0.04 (n = 25)", "0.05 (n = 25)", "fraction of cases"]);
        svg.assert_legend_outside(&["0.03 (n = 24)", "0.04 (n = 25)", "0.05 (n = 25)"]);
    }
    assert!(Svg::read(&figs[0].path).has("final_speed_ratio [Ω/ω_n]"));
    // Each curve is a step function: two vertices per case plus the two ends.
    assert_eq!(Svg::read(&figs[0].path).curves(), [2 * 24 + 2, 2 * 25 + 2, 2 * 25 + 2]);
    keep(&figs);
}

#[test]
fn convergence_ends_at_the_estimate_of_the_data() {
    let dir = tempfile::tempdir().unwrap();
    let runs = 30;
    let sweep = sweep_csv(dir.path(), 2, runs);
    let grid = vec!["rotor.drive.torque".to_string()];
    let events = ep::key_events(&["metric:passed_resonance".into(), "final:pins.inserted".into()]);
    assert_eq!(events, ["metric:passed_resonance"]);
    let figs = ep::convergence(&sweep, &grid, &events, dir.path()).unwrap();
    assert_eq!(figs.len(), 1);
    let svg = Svg::read(&figs[0].path);
    assert_eq!(svg.count("polygon"), 2, "one Wilson band per grid point");
    // One running estimate per grid point, drawn to n = N (the failed case left out).
    assert_eq!(svg.curves(), [runs - 1, runs]);
    for (p, torque) in [(0, "0.03"), (1, "0.04")] {
        let h = hits_of(p, runs);
        let (k, n) = (h.iter().filter(|b| **b).count(), h.len());
        let e = event_stats(k, n).unwrap();
        assert_eq!(e.p, k as f64 / n as f64);
        let want = format!("{torque}: p = {:.3} [{:.3}, {:.3}], {k}/{n}", e.p, e.p_lo, e.p_hi);
        assert!(svg.has(&want), "no `{want}` in {:?}", svg.texts);
    }
    keep(&figs);
}

/// Two grid points with the same outcomes in every case (never, then always, the hardest case
/// for a chart: the curves lie on one another at p = 0 and p = 1): both stay visible by their
/// markers, of distinct shapes and at distinct places, and the legend is clear of the data.
#[test]
fn convergence_keeps_equal_series_visible() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv =
        "case,name,status,end_time,steps,rotor.drive.torque,metric:passed_resonance,metric:captured,error\n"
            .to_string();
    for (p, torque) in ["0.03", "0.05"].iter().enumerate() {
        for j in 0..40 {
            let k = 40 * p + j;
            csv += &format!(
                "{k},\"rotor.drive.torque={torque},sample={j}\",completed,8,8000,{torque},false,true,\n"
            );
        }
    }
    let sweep = write(dir.path(), "sweep.csv", &csv);
    let grid = vec!["rotor.drive.torque".to_string()];
    let events = ["metric:passed_resonance".to_string(), "metric:captured".to_string()];
    let figs = ep::convergence(&sweep, &grid, &events, dir.path()).unwrap();
    assert_eq!(figs.len(), 2);
    for f in &figs {
        let svg = Svg::read(&f.path);
        // Point 0.03 has circles (blue), point 0.05 squares (orange): the data's and the key's.
        let circles = svg.markers("circle", "#1F77B4");
        let squares: Vec<(f64, f64)> = svg.markers("rect", "#FF7F0E");
        assert!(circles.len() > 8 && squares.len() > 8, "{}: {circles:?} {squares:?}", f.path.display());
        assert_eq!(svg.markers("rect", "#1F77B4").len(), 1, "no squares of point 0.03 but its key's band");
        // The curves coincide, their markers do not.
        let d = svg::nearest(&circles, &squares);
        assert!(d > 8.0, "{}: markers {d} px apart", f.path.display());
        svg.assert_legend_outside(&["0.03: p = ", "0.05: p = ", "rotor.drive.torque"]);
    }
    keep(&figs);
}

#[test]
fn key_events_fall_back_to_every_event() {
    let all: Vec<String> = ["metric:full_rub", "metric:wall_contact"].iter().map(|s| s.to_string()).collect();
    assert_eq!(ep::key_events(&all), all);
    let some: Vec<String> = ["metric:backward_whirl", "metric:full_rub", "metric:passed_resonance"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(ep::key_events(&some), ["metric:passed_resonance", "metric:backward_whirl"]);
}

#[test]
fn running_wilson_interval_matches_the_statistics() {
    let hits: Vec<bool> = (0..137).map(|i| (i * 7919) % 11 < 4).collect();
    let run = ep::running_estimate(&hits);
    assert_eq!(run.len(), hits.len());
    let k = hits.iter().filter(|b| **b).count();
    assert_eq!(*run.last().unwrap(), event_stats(k, hits.len()).unwrap());
    for (i, e) in run.iter().enumerate() {
        let k = hits[..=i].iter().filter(|b| **b).count();
        assert_eq!(*e, event_stats(k, i + 1).unwrap(), "n = {}", i + 1);
    }
    assert!(ep::running_estimate(&[]).is_empty());
}

#[test]
fn sobol_bars_draw_s1_and_st_per_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = "output,parameter,S1,S1_conf,ST,ST_conf\n".to_string();
    let params = ["rotor.x0", "rotor.pin.zeta", "rotor.drive.torque"];
    for out in ["final:rotor.x", "metric:passed_resonance", "metric:final_speed_ratio", "metric:pin_impacts"]
    {
        for (i, p) in params.iter().enumerate() {
            let s1 = 0.1 + 0.2 * i as f64;
            // One huge interval (a tiny ensemble): drawn to the edge with an arrowhead.
            let st_conf = if i == 0 && out == "metric:passed_resonance" { 3e16 } else { 0.05 };
            csv += &format!("{out},{p},{s1},0.04,{},{st_conf}\n", s1 + 0.1);
        }
    }
    let sens = write(dir.path(), "sensitivity.csv", &csv);
    let wanted = ep::sobol_outputs(
        &["metric:passed_resonance".into(), "final:pins.inserted".into()],
        &["metric:final_speed_ratio".into(), "metric:pin_impacts".into()],
    );
    assert_eq!(wanted, ["metric:passed_resonance", "metric:final_speed_ratio"]);
    let figs = ep::sobol_bars(&sens, &wanted, dir.path()).unwrap();
    assert_eq!(figs.len(), 2);
    for f in &figs {
        let svg = Svg::read(&f.path);
        // The S1 and ST colours: a bar per parameter and the legend's swatch.
        assert_eq!(svg.count_with("rect", "fill", "#1F77B4"), params.len() + 1, "{}", f.path.display());
        assert_eq!(svg.count_with("rect", "fill", "#FF7F0E"), params.len() + 1, "{}", f.path.display());
        svg.assert_has(params.iter().copied().chain(["S1 (first order)", "ST (total)"]));
    }
    let svg = Svg::read(&figs[0].path);
    assert_eq!(svg.count("polygon"), 2, "the huge bar runs off both ends: two arrowheads");
    assert!(svg.has("ST rotor.x0: 0.200 ± 3.00e16"), "{:?}", svg.texts);
    svg.assert_legend_outside(&["S1 (first order)", "ST (total)", "ST rotor.x0: 0.200 ± 3.00e16"]);
    assert_eq!(Svg::read(&figs[1].path).count("polygon"), 0);
    // All outputs when none is asked for.
    assert_eq!(ep::sobol_bars(&sens, &[], &dir.path().join("all")).unwrap().len(), 4);
    keep(&figs);
}

#[test]
fn sobol_bars_draw_a_panel_per_grid_point() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = "rotor.pin.count,output,parameter,S1,S1_conf,ST,ST_conf\n".to_string();
    for count in ["4", "8"] {
        for p in ["rotor.x0", "rotor.pin.zeta"] {
            csv += &format!("{count},metric:passed_resonance,{p},0.3,0.1,0.5,0.1\n");
        }
    }
    let sens = write(dir.path(), "sensitivity.csv", &csv);
    let figs = ep::sobol_bars(&sens, &[], dir.path()).unwrap();
    let svg = Svg::read(&figs[0].path);
    assert_eq!(svg.count_with("rect", "fill", "#1F77B4"), 2 * 2 + 1);
    assert!(svg.has("rotor.pin.count = 4") && svg.has("rotor.pin.count = 8"), "{:?}", svg.texts);
    keep(&figs);
}

/// A trajectory CSV: the orbit x = A cos(wt), y = A sin(wt) plus `dx(t)` on x.
fn trajectory(dir: &Path, name: &str, times: &[f64], dx: impl Fn(f64) -> f64) -> PathBuf {
    let mut csv = "time,rotor.x,rotor.y,rotor.omega\n".to_string();
    for &t in times {
        let (s, c) = (13.0 * t).sin_cos();
        csv += &format!("{t},{},{},13\n", 1e-3 * c + dx(t), 1e-3 * s);
    }
    write(dir, name, &csv)
}

#[test]
fn divergence_plots_the_distance_on_a_log_axis() {
    let dir = tempfile::tempdir().unwrap();
    let times: Vec<f64> = (0..=4000).map(|k| k as f64 * 1e-3).collect();
    let a = trajectory(dir.path(), "a.csv", &times, |_| 0.0);
    // Grows by e every 0.25 s from 1e-12 m, saturating at 1 cm; identical in the 0.5 s to 0.6 s
    // window (distance 0: floored for the log axis).
    let grow = |t: f64| if (0.5..0.6).contains(&t) { 0.0 } else { (1e-12 * (4.0 * t).exp()).min(1e-2) };
    let b = trajectory(dir.path(), "b.csv", &times, grow);
    let spec = Divergence { variable: "rotor.x0".into(), delta: 1e-12 };
    let path = dir.path().join("divergence.svg");
    let curve = ep::divergence(&a, &b, &Layout::default(), &spec, Some(0.01), &path).unwrap();
    assert_eq!(curve.time.len(), times.len());
    assert!((curve.distance[0] - 1e-12).abs() < 1e-18, "{}", curve.distance[0]);
    assert_eq!(curve.distance[550], 0.0, "not floored in the returned curve");
    let want = 0.25 * (1e-6f64 / 1e-12).ln();
    let t = curve.first_above(1e-6).unwrap();
    assert!((t - want).abs() < 2e-3, "{t} vs {want}");
    let svg = Svg::read(&path);
    svg.assert_has(["rotor.x0 differs by 1e-12", "1e-16", "1e-12", "1e-2", "2 r0 = 10.000 mm", "time [s]"]);
    svg.assert_legend_outside(&["initial difference of rotor.x0", "2 r0 = 10.000 mm", "distance (floored"]);
    // The distance (1 px), the initial difference and 2 r0 (dashed: many short segments).
    assert!(svg.count_with("polyline", "stroke", "#1F5AB4") >= 2);

    // Runs recorded at different times: b is interpolated onto a's times within its span.
    let coarse: Vec<f64> = (0..=1000).map(|k| k as f64 * 3e-3 + 1e-3).collect();
    let c = trajectory(dir.path(), "c.csv", &coarse, |_| 2e-9);
    let curve = ep::divergence(&a, &c, &Layout::default(), &spec, None, &dir.path().join("d2.svg")).unwrap();
    assert_eq!(curve.time.first(), Some(&1e-3));
    assert!(curve.time.last().unwrap() <= &3.001);
    // Linear interpolation of a circle at 3 ms steps errs by ~ A (w dt)^2 / 8 = 1.9e-7 m at most.
    assert!(curve.distance.iter().all(|d| (d - 2e-9).abs() < 3e-7), "{:?}", &curve.distance[..5]);
    if let Ok(keep) = std::env::var("STUDIES_PLOT_DIR") {
        std::fs::copy(&path, Path::new(&keep).join("divergence.svg")).unwrap();
    }
}
