//! The flagship ensemble's starts part its runs before their first impacts (BENCHMARKS.md 5c).
//! Starts closer than the integrator's own error go through the same first impacts, so an
//! ensemble of them is conditioned on one numerical trajectory and its statistics move with the
//! integrator and its tolerance. Both sides are checked on the elastic-pins point of
//! `studies/flagship-ensemble.toml`, stopped at 2.5 s (the first pin impacts are at ~1.9 s).

use master::study::Study;
use master::sweep::{run_study, StudyOptions};
use std::collections::BTreeSet;

const RUNS: usize = 12;
const STOP: f64 = 2.5;

/// The elastic-pins point of the flagship ensemble as TOML: `runs` runs to `stop`, its starts
/// perturbed by the study's own amount or by `perturb`.
fn elastic_point(runs: usize, stop: f64, perturb: Option<f64>) -> String {
    let file = system_tests::root().join("studies").join("flagship-ensemble.toml");
    let text = std::fs::read_to_string(&file).expect("studies/flagship-ensemble.toml");
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        // Only the first point (elastic-pins): drop the other [[sweep.case]] tables.
        if line.starts_with("[[sweep.case]]") && out.contains("[[sweep.case]]") {
            skipping = true;
        }
        if line.starts_with("[sweep.random]") || line.starts_with("[analysis") {
            skipping = false;
        }
        if line.starts_with("[analysis.divergence]") {
            break;
        }
        let line = match line {
            l if l.starts_with("samples =") => format!("samples = {runs}"),
            l if l.starts_with("stop =") => format!("stop = {stop}"),
            l if l.starts_with("\"rotor.x0\" = { perturb") && perturb.is_some() => {
                format!("\"rotor.x0\" = {{ perturb = {:e} }}", perturb.expect("checked"))
            }
            l => l.to_string(),
        };
        if !skipping {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// (pin impacts, wall impacts) at `STOP` of each run of the elastic-pins point, its starts
/// perturbed by the study's own amount or by `perturb`.
fn impacts_at_stop(perturb: Option<f64>) -> Vec<(i64, i64)> {
    let file = system_tests::root().join("studies").join("flagship-ensemble.toml");
    let study = Study::parse(&elastic_point(RUNS, STOP, perturb), &file).expect("the edited study parses");
    let dir = tempfile::tempdir().expect("a temporary folder");
    let opts = StudyOptions { jobs: 2, out: Some(dir.path().to_path_buf()), ..Default::default() };
    let outcome = run_study(&study, &opts).expect("the ensemble runs");
    assert_eq!(outcome.failed(), 0);
    let table = std::fs::read_to_string(outcome.out_dir.join("sweep.csv")).expect("sweep.csv");
    let mut lines = table.lines();
    let head: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let at = |name: &str| head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (pins, wall) = (at("final:rotor.impacts.pins"), at("final:rotor.impacts.wall"));
    let rows: Vec<(i64, i64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |k: usize| f[k].parse::<f64>().unwrap_or_else(|_| panic!("{l}")) as i64;
            (n(pins), n(wall))
        })
        .collect();
    assert_eq!(rows.len(), RUNS);
    rows
}

#[test]
fn the_studys_starts_part_the_runs_before_their_first_impacts_are_shared() {
    let runs = impacts_at_stop(None);
    let distinct: BTreeSet<_> = runs.iter().collect();
    assert!(distinct.len() >= 3, "{RUNS} runs, only {} impact counts at {STOP} s: {runs:?}", distinct.len());
}

/// The failure the study's perturbation avoids: starts 1e-12 m apart are still one trajectory
/// at 2.5 s (measured on two integrators: all 40 runs alike at 2.5 s, parted by 3 s).
#[test]
fn starts_within_the_integrators_error_share_their_first_impacts() {
    let runs = impacts_at_stop(Some(1e-12));
    let distinct: BTreeSet<_> = runs.iter().collect();
    assert_eq!(distinct.len(), 1, "{runs:?}");
}

/// `pinstudy run` says so in the ensemble's report (and on stderr) when the starts are too close;
/// the study's own perturbation draws no warning.
#[test]
fn the_report_warns_about_starts_within_the_integrators_error() {
    let report = |perturb: Option<f64>| {
        let dir = tempfile::tempdir().expect("a temporary folder");
        // The FMU paths are relative to the study's folder: make them absolute for the copy.
        let fmus = system_tests::root().join("target").join("fmu");
        let text =
            elastic_point(2, 0.01, perturb).replace("\"../target/fmu", &format!("\"{}", fmus.display()));
        let file = dir.path().join("study.toml");
        std::fs::write(&file, text).expect("the study copy");
        let opts = StudyOptions { jobs: 1, out: Some(dir.path().join("out")), ..Default::default() };
        let outcome = studies::runner::run(&file, &opts, false).expect("the ensemble runs");
        std::fs::read_to_string(outcome.report).expect("report.md")
    };
    let warned = report(Some(1e-12));
    assert!(
        warned.contains("**Warning:**") && warned.contains("`rotor.x0` is perturbed by 1e-12 m"),
        "{warned}"
    );
    assert!(!report(None).contains("**Warning:**"));
}
