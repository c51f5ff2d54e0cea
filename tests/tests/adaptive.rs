//! The adaptive algorithm (issue 29) against a known answer: two `oscillator.fmu` instances
//! coupled crosswise are a damped two-mass oscillator, each half stepped exactly with its inputs
//! held, so every error is the coupling's. With m = 1, k = 1, kc = 20, c = 2, cg = 0.4 on both
//! masses, the modes decouple: q1 = (x1 + x2)/2 with q1'' + cg q1' + k q1 = 0, and
//! q2 = (x1 - x2)/2 with q2'' + (cg + 2c) q2' + (k + 2 kc) q2 = 0, from x1 = 1, x2 = 0 at rest.
//! The fast mode dies in about a second; the slow one rings for 20 s.
//!
//! Fixed-step Gauss-Seidel is first order (error proportional to h). The adaptive algorithm
//! controls the local error, which is of order H^2, so its global error goes as the square root
//! of its tolerance: 10x tighter, about 3.2x smaller (what the order predicts). At equal global
//! error it takes fewer FMU steps than any fixed step, because its steps follow the motion.
//! Needs `cargo xtask pack` first.

use master::sweep::StudyOptions;
use std::path::Path;
use studies::table::Table;
use system_tests::root;

const STOP: f64 = 20.0;
const GRID: f64 = 0.1;

/// The exact x1, x2 at t.
fn exact(t: f64) -> (f64, f64) {
    // q'' + c2 q' + w02 q = 0, q(0) = 1/2, q'(0) = 0, underdamped
    let damped = |w02: f64, c2: f64| {
        let z = c2 / 2.0;
        let wd = (w02 - z * z).sqrt();
        0.5 * (-z * t).exp() * ((wd * t).cos() + z / wd * (wd * t).sin())
    };
    let (q1, q2) = (damped(1.0, 0.4), damped(41.0, 4.4));
    (q1 + q2, q1 - q2)
}

struct Run {
    /// Largest |x - exact| of both masses on the output grid.
    error: f64,
    fmu_steps: f64,
    summary: serde_json::Value,
    times: Vec<f64>,
}

fn run(dir: &Path, name: &str, algorithm: &str, step: f64, atol: Option<f64>) -> Run {
    let fmu = root().join("target/fmu/oscillator.fmu");
    assert!(fmu.exists(), "{} is missing: run `cargo xtask pack` first", fmu.display());
    let every = (GRID / step).round() as i64;
    let mut text = format!(
        "[experiment]\nstop = {STOP}\nstep = {step}\nalgorithm = \"{algorithm}\"\norder = [\"a\", \"b\"]\n"
    );
    if let Some(atol) = atol {
        // An absolute test: the error measured is the largest absolute one.
        text += &format!("[experiment.adaptive]\nrtol = 1e-9\natol = {atol}\n");
    }
    for (n, x0) in [("a", 1.0), ("b", 0.0)] {
        text += &format!(
            "[fmu.{n}]\npath = \"{}\"\n[fmu.{n}.parameters]\nx0 = {x0}\nk = 1.0\nkc = 20.0\nc = 2.0\ncg = 0.4\n",
            fmu.display()
        );
    }
    text += "[connections]\n\"a.x\" = \"b.x_other\"\n\"a.v\" = \"b.v_other\"\n\"b.x\" = \"a.x_other\"\n\"b.v\" = \"a.v_other\"\n";
    text += &format!("[record]\nvariables = [\"a.x\", \"b.x\"]\nevery = {every}\n");
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let study = master::study::Study::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.join(name);
    let opts = StudyOptions { out: Some(out.clone()), ..Default::default() };
    let outcome = master::sweep::run_study(&study, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(outcome.failed(), 0);
    let t = Table::from_path(&out.join("results.csv")).unwrap();
    let (x1, x2) = (t.require("a.x").unwrap(), t.require("b.x").unwrap());
    let times = t.time().to_vec();
    let error = (times.iter().zip(x1.iter().zip(x2)))
        .map(|(&t, (a, b))| {
            let (e1, e2) = exact(t);
            (a - e1).abs().max((b - e2).abs())
        })
        .fold(0.0, f64::max);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let fmu_steps = match summary.get("coupling") {
        Some(c) => c["fmu_steps"].as_f64().unwrap(),
        None => 2.0 * summary["steps"].as_f64().unwrap(),
    };
    Run { error, fmu_steps, summary, times }
}

#[test]
fn the_adaptive_algorithm_follows_its_tolerance_and_beats_every_fixed_step() {
    let d = tempfile::tempdir().unwrap();
    // Fixed steps: first order, error / h about constant.
    let fixed: Vec<(f64, Run)> = [0.02, 0.01, 0.005]
        .iter()
        .map(|&h| (h, run(d.path(), &format!("fixed-{h}"), "gauss-seidel", h, None)))
        .collect();
    let slopes: Vec<f64> = fixed.iter().map(|(h, r)| r.error / h).collect();
    for s in &slopes {
        assert!(
            (s / slopes[0] - 1.0).abs() < 0.1,
            "fixed-step Gauss-Seidel is not first order: error/h = {slopes:?}"
        );
    }
    let per_h = slopes.iter().sum::<f64>() / slopes.len() as f64;
    // Adaptive at three tolerances, on the 0.1 s output grid.
    let tols = [1e-3, 1e-4, 1e-5];
    let adaptive: Vec<Run> =
        tols.iter().map(|&a| run(d.path(), &format!("adaptive-{a}"), "adaptive", GRID, Some(a))).collect();
    for w in adaptive.windows(2) {
        let ratio = w[0].error / w[1].error;
        // Local error ~ H^2 controlled to the tolerance: global ~ tol^(1/2), sqrt(10) = 3.16.
        assert!((2.2..4.5).contains(&ratio), "10x tighter gave {ratio:.2}x smaller, not about 3.2x");
    }
    for (a, r) in tols.iter().zip(&adaptive) {
        // The fixed step with the same error, by the first-order law, and what it costs.
        let h_same = r.error / per_h;
        let fixed_steps = 2.0 * STOP / h_same;
        let gain = fixed_steps / r.fmu_steps;
        println!(
            "atol {a:e}: error {:.3e} in {} FMU steps; a fixed step of {h_same:.2e} s gives it in {fixed_steps:.0} (x{gain:.1})",
            r.error, r.fmu_steps
        );
        assert!(
            gain > 2.0,
            "atol {a}: only x{gain:.2} fewer FMU steps than the fixed step of the same error"
        );
        let c = &r.summary["coupling"];
        let attempts = c["accepted"].as_f64().unwrap() + c["rejected"].as_f64().unwrap();
        assert_eq!(r.fmu_steps, 6.0 * attempts, "2 instances x 3 steps per attempt: {c}");
        assert!(c["h_max"].as_f64().unwrap() <= GRID * (1.0 + 1e-12), "{c}");
        assert!(c["h_min"].as_f64().unwrap() < c["h_max"].as_f64().unwrap(), "the step did not vary: {c}");
        assert!(c["max_error"].as_f64().unwrap() <= 1.0 && c["forced"] == 0, "{c}");
        assert_eq!(r.summary["algorithm"], "adaptive");
        // The output grid is hit exactly: start + k step, as a fixed-step run writes it.
        assert_eq!(r.times.len(), 201);
        for (k, t) in r.times.iter().enumerate() {
            assert_eq!(*t, k as f64 * GRID, "row {k}");
        }
    }
}

/// `sync`: the macro steps land on every multiple of the period, also between output points
/// (a sampled controller's clock): with a 0.1 s grid and a 0.025 s sync the run takes at
/// least 4 steps per output interval, and the answer stays within its tolerance's error.
#[test]
fn sync_points_are_hit_inside_the_output_grid() {
    let d = tempfile::tempdir().unwrap();
    let fmu = root().join("target/fmu/oscillator.fmu");
    assert!(fmu.exists(), "run `cargo xtask pack` first");
    let text = format!(
        "[experiment]\nstop = 2.0\nstep = 0.1\nalgorithm = \"adaptive\"\norder = [\"a\", \"b\"]\n[experiment.adaptive]\natol = 1e-2\nrtol = 1e-9\nsync = 0.025\n\
         [fmu.a]\npath = \"{0}\"\n[fmu.a.parameters]\nx0 = 1.0\ncg = 0.4\n[fmu.b]\npath = \"{0}\"\n[fmu.b.parameters]\ncg = 0.4\n\
         [connections]\n\"a.x\" = \"b.x_other\"\n\"a.v\" = \"b.v_other\"\n\"b.x\" = \"a.x_other\"\n\"b.v\" = \"a.v_other\"\n",
        fmu.display()
    );
    let file = d.path().join("sync.toml");
    std::fs::write(&file, text).unwrap();
    let study = master::study::Study::load(&file).unwrap();
    let opts = StudyOptions { out: Some(d.path().join("out")), ..Default::default() };
    let outcome = master::sweep::run_study(&study, &opts).unwrap();
    assert_eq!(outcome.failed(), 0);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("out/summary.json")).unwrap()).unwrap();
    let c = &s["coupling"];
    assert!(c["accepted"].as_f64().unwrap() >= 80.0, "2 s / 0.025 s = 80 sync intervals: {c}");
    assert!(c["h_max"].as_f64().unwrap() <= 0.025 * (1.0 + 1e-9), "{c}");
}

/// Runs `text` (a study) in `dir`; the results table.
fn run_text(dir: &Path, name: &str, text: &str) -> Table {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let study = master::study::Study::load(&file).unwrap_or_else(|e| panic!("{name}: {e}"));
    let out = dir.join(name);
    let opts = StudyOptions { out: Some(out.clone()), ..Default::default() };
    let outcome = master::sweep::run_study(&study, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(outcome.failed(), 0, "{name}");
    Table::from_path(&out.join("results.csv")).unwrap()
}

/// The Reference FMUs (FMI 2.0, built by scripts/reference-fmus.sh), FMUs this project did not
/// write, under the adaptive algorithm with a tolerance no step fails: then every macro step is
/// the two half steps taken after a rollback, so the run must equal the fixed-step run at half
/// the grid bit for bit, which holds only if every FMU state is restored exactly. VanDerPol
/// feeds Feedthrough (a connection the error test watches); BouncingBall bounces alone.
#[test]
fn with_a_loose_tolerance_the_reference_fmus_run_as_at_half_the_step_bit_for_bit() {
    let dir = root().join("target/reference-fmus/2/fmus");
    assert!(dir.join("VanDerPol.fmu").exists(), "run `bash scripts/reference-fmus.sh` first");
    let d = tempfile::tempdir().unwrap();
    let loose = "[experiment.adaptive]\nrtol = 1e6\natol = 1e6\n";
    let chain = |alg: &str, step: f64, every: u32, extra: &str| {
        format!(
            "[experiment]\nstop = 5.0\nstep = {step}\nalgorithm = \"{alg}\"\n{extra}\
             [fmu.vdp]\npath = \"{0}/VanDerPol.fmu\"\n[fmu.ft]\npath = \"{0}/Feedthrough.fmu\"\n\
             [connections]\n\"vdp.x0\" = \"ft.Float64_continuous_input\"\n\
             [record]\nvariables = [\"vdp.x0\", \"vdp.x1\", \"ft.Float64_continuous_output\"]\nevery = {every}\n",
            dir.display()
        )
    };
    let ball = |alg: &str, step: f64, every: u32, extra: &str| {
        format!(
            "[experiment]\nstop = 3.0\nstep = {step}\nalgorithm = \"{alg}\"\n{extra}\
             [fmu.ball]\npath = \"{}/BouncingBall.fmu\"\n[record]\nvariables = [\"ball.h\", \"ball.v\"]\nevery = {every}\n",
            dir.display()
        )
    };
    for (name, study) in [("chain", &chain as &dyn Fn(&str, f64, u32, &str) -> String), ("ball", &ball)] {
        let adaptive = run_text(d.path(), &format!("{name}-adaptive"), &study("adaptive", 0.02, 1, loose));
        let fixed = run_text(d.path(), &format!("{name}-fixed"), &study("gauss-seidel", 0.01, 2, ""));
        assert_eq!(adaptive.time(), fixed.time(), "{name}");
        for c in adaptive.names().iter().filter(|c| c.as_str() != "time") {
            assert_eq!(adaptive.require(c).unwrap(), fixed.require(c).unwrap(), "{name}: {c}");
        }
        assert!(adaptive.require(&adaptive.names()[1]).unwrap().iter().any(|&x| x != 0.0), "{name} moved");
    }
}

/// SSP export and import carry the adaptive algorithm in cosim's annotation (algorithm, rtol,
/// atol, h_min, h_max, sync, per-variable tolerances): the SSP run back equals the study's run
/// bit for bit, with the same statistics.
#[test]
fn the_adaptive_settings_travel_through_ssp() {
    let d = tempfile::tempdir().unwrap();
    let fmu = root().join("target/fmu/oscillator.fmu");
    assert!(fmu.exists(), "run `cargo xtask pack` first");
    let text = format!(
        "[experiment]\nstop = 5.0\nstep = 0.1\nalgorithm = \"adaptive\"\norder = [\"a\", \"b\"]\n\
         [experiment.adaptive]\nrtol = 1e-9\natol = 1e-3\nh_min = 1e-6\nh_max = 0.05\nsync = 0.025\n\
         [experiment.adaptive.tolerances]\n\"a.v\" = {{ atol = 1e-4 }}\n\
         [fmu.a]\npath = \"{0}\"\n[fmu.a.parameters]\nx0 = 1.0\nkc = 20.0\nc = 2.0\ncg = 0.4\n\
         [fmu.b]\npath = \"{0}\"\n[fmu.b.parameters]\nkc = 20.0\nc = 2.0\ncg = 0.4\n\
         [connections]\n\"a.x\" = \"b.x_other\"\n\"a.v\" = \"b.v_other\"\n\"b.x\" = \"a.x_other\"\n\"b.v\" = \"a.v_other\"\n\
         [record]\nvariables = [\"a.x\", \"b.x\", \"a.v\"]\n",
        fmu.display()
    );
    let file = d.path().join("osc.toml");
    std::fs::write(&file, &text).unwrap();
    let study = master::study::Study::load(&file).unwrap();
    let ssp = d.path().join("osc.ssp");
    master::ssp::export(&study, &Default::default(), &ssp).unwrap_or_else(|e| panic!("{e}"));
    let back = master::load::study(&ssp).unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (&study.experiment, &back.experiment);
    assert_eq!((b.algorithm, &b.adaptive), (a.algorithm, &a.adaptive));
    assert_eq!(b.adaptive.tolerances, vec![("a.v".to_string(), 1e-9, 1e-4)]);
    let mut runs = Vec::new();
    for (name, s) in [("study", &study), ("ssp", &back)] {
        let out = d.path().join(name);
        let opts = StudyOptions { out: Some(out.clone()), ..Default::default() };
        assert_eq!(master::sweep::run_study(s, &opts).unwrap().failed(), 0);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        runs.push((std::fs::read(out.join("results.csv")).unwrap(), summary["coupling"]["accepted"].clone()));
    }
    assert!(runs[0].1.as_f64().unwrap() >= 200.0, "sync 0.025 over 5 s: {:?}", runs[0].1);
    assert_eq!(runs[0], runs[1]);
}
