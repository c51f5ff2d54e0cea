//! The master on FMUs it did not build: pythonfmu FMUs from `tests/fmus/*.py`. Skipped (with a
//! message) when the venv is absent.

mod common;

use common::{cosim, pythonfmu, pythonfmu3};
use std::path::Path;

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows =
        r.records().map(|rec| rec.unwrap().iter().map(|f| f.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

fn column(h: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.iter().map(|r| r[i]).collect()
}

fn chain_study(dir: &Path, ramp: &Path, gain: &Path, algorithm: &str, out: &str) -> std::path::PathBuf {
    let p = dir.join(format!("{out}.toml"));
    std::fs::write(
        &p,
        format!(
            r#"[experiment]
start = 0.0
stop = 2.0
step = 0.05
algorithm = "{algorithm}"
[fmu.ramp]
path = "{}"
[fmu.ramp.parameters]
slope = 2
[fmu.gain]
path = "{}"
[fmu.gain.parameters]
k = 3.0
[connections]
"ramp.y" = "gain.u"
[record]
variables = ["ramp.*", "gain.y", "gain.x"]
[output]
dir = "{out}"
"#,
            ramp.display(),
            gain.display()
        ),
    )
    .unwrap();
    p
}

/// Ramp y = a t feeds Gain (y = k u, x' = u with u held over the step). Gauss-Seidel steps the
/// ramp first, so the gain sees u = a t_{n+1}; Jacobi gives it u = a t_n: exactly one step of
/// delay. Closed forms: y_GS(t) = k a t, y_J(t) = k a (t - h); x_GS(t_n) = a h^2 n(n+1)/2,
/// x_J(t_n) = a h^2 n(n-1)/2.
#[test]
fn gauss_seidel_and_jacobi_differ_by_one_step_of_delay() {
    let (Some(ramp), Some(gain)) = (pythonfmu("Ramp"), pythonfmu("Gain")) else { return };
    let d = tempfile::tempdir().unwrap();
    let (a, k, h) = (2.0, 3.0, 0.05);
    let mut results = Vec::new();
    for alg in ["gauss-seidel", "jacobi"] {
        let s = chain_study(d.path(), &ramp, &gain, alg, alg);
        let out = cosim().arg("run").arg(&s).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        results.push(read_csv(&d.path().join(alg).join("results.csv")));
    }
    let (hg, rg) = &results[0];
    let (hj, rj) = &results[1];
    assert_eq!(hg, &vec!["time", "ramp.y", "ramp.n", "ramp.even", "gain.y", "gain.x"]);
    assert_eq!(rg.len(), 41);
    let t = column(hg, rg, "time");
    let (yg, yj) = (column(hg, rg, "gain.y"), column(hj, rj, "gain.y"));
    let (xg, xj) = (column(hg, rg, "gain.x"), column(hj, rj, "gain.x"));
    for n in 1..t.len() {
        let nf = n as f64;
        assert!((t[n] - nf * h).abs() < 1e-12);
        assert!((yg[n] - k * a * t[n]).abs() < 1e-9, "GS y at {}", t[n]);
        assert!((yj[n] - k * a * (t[n] - h)).abs() < 1e-9, "Jacobi y at {}", t[n]);
        assert!((xg[n] - a * h * h * nf * (nf + 1.0) / 2.0).abs() < 1e-9);
        assert!((xj[n] - a * h * h * nf * (nf - 1.0) / 2.0).abs() < 1e-9);
        // The one-step delay, directly: Jacobi at t_n equals Gauss-Seidel at t_{n-1}.
        assert!((yj[n] - yg[n - 1]).abs() < 1e-9);
        assert!((xj[n] - xg[n - 1]).abs() < 1e-9);
    }
    // Integer and Boolean outputs arrive as numbers.
    let nn = column(hg, rg, "ramp.n");
    let even = column(hg, rg, "ramp.even");
    assert_eq!(nn[7], 7.0);
    assert_eq!((even[7], even[8]), (0.0, 1.0));
}

/// A foreign FMI 3.0 FMU (pythonfmu3) fed by a foreign FMI 2.0 one (pythonfmu): the chain of
/// the test above with the FMI 3.0 gain gives the FMI 2.0 gain's results bit for bit, under
/// both algorithms.
#[test]
fn a_pythonfmu3_fmu_in_a_chain_with_an_fmi2_one_equals_its_fmi2_twin() {
    let (Some(ramp), Some(gain), Some(gain3)) = (pythonfmu("Ramp"), pythonfmu("Gain"), pythonfmu3("Gain3"))
    else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    for alg in ["gauss-seidel", "jacobi"] {
        let mut results = Vec::new();
        for (g, out) in [(&gain, format!("{alg}-2")), (&gain3, format!("{alg}-3"))] {
            let s = chain_study(d.path(), &ramp, g, alg, &out);
            let run = cosim().arg("run").arg(&s).output().unwrap();
            assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
            results.push(read_csv(&d.path().join(&out).join("results.csv")));
        }
        assert_eq!(results[0].1.len(), 41);
        assert!(results[0].1.last().unwrap()[4] > 10.0, "the gain's output grew: {:?}", results[0].1.last());
        assert_eq!(results[0], results[1], "{alg}: the FMI 3.0 gain differs from the FMI 2.0 one");
    }
}

#[test]
fn results_equal_fmpys_and_fmpy_reads_our_csv() {
    let Some(ramp) = pythonfmu("Ramp") else { return };
    let d = tempfile::tempdir().unwrap();
    let s = common::one_instance_study(
        d.path(),
        "one",
        "r",
        &ramp,
        "stop = 1.0\nstep = 0.1",
        "[fmu.r.parameters]\nslope = 0.7",
    );
    let out = cosim().arg("run").arg(&s).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = d.path().join("one/results.csv");
    let (h, rows) = read_csv(&csv);
    let ours = column(&h, &rows, "r.y");
    let script = format!(
        r#"
import fmpy, fmpy.util
r = fmpy.simulate_fmu({fmu:?}, stop_time=1.0, step_size=0.1, output_interval=0.1, start_values={{'slope': 0.7}}, output=['y'])
print(' '.join(repr(float(v)) for v in r['y']))
c = fmpy.util.read_csv({csv:?})
print(' '.join(c.dtype.names))
print(repr(float(c['r.y'][-1])))
"#,
        fmu = ramp.display().to_string(),
        csv = csv.display().to_string()
    );
    let text = common::run_python(&script);
    let mut lines = text.lines();
    let fmpy: Vec<f64> = lines.next().unwrap().split(' ').map(|v| v.parse().unwrap()).collect();
    assert_eq!(fmpy.len(), ours.len());
    for (a, b) in fmpy.iter().zip(&ours) {
        assert_eq!(a, b, "fmpy {fmpy:?} vs ours {ours:?}");
    }
    assert_eq!(lines.next().unwrap(), "time r.y r.n r.even");
    assert_eq!(lines.next().unwrap().parse::<f64>().unwrap(), *ours.last().unwrap());
}

#[test]
fn discard_with_terminated_ends_the_run_cleanly() {
    let Some(stopper) = pythonfmu("Stopper") else { return };
    let d = tempfile::tempdir().unwrap();
    let s = common::one_instance_study(
        d.path(),
        "stop",
        "s",
        &stopper,
        "stop = 1.0\nstep = 0.1",
        "[fmu.s.parameters]\nstop_at = 0.45",
    );
    let out = cosim().arg("run").arg(&s).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let (h, rows) = read_csv(&d.path().join("stop/results.csv"));
    assert_eq!(column(&h, &rows, "time").last().copied(), Some(0.4));
    assert_eq!(column(&h, &rows, "s.n").last().copied(), Some(4.0));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("stop/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "terminated");
    assert_eq!(summary["terminated_by"], "s");
    assert_eq!(summary["end_time"], 0.4);
}

#[test]
fn an_fmu_that_aborts_the_process_leaves_only_whole_rows() {
    use std::os::unix::process::ExitStatusExt;
    let Some(faulty) = pythonfmu("Faulty") else { return };
    let d = tempfile::tempdir().unwrap();
    // long enough (20 000 steps) for the recorder's timed flushes to have written rows
    let s = common::one_instance_study(
        d.path(),
        "a",
        "f",
        &faulty,
        "stop = 30.0\nstep = 0.001",
        "[fmu.f.parameters]\nabort_at = 20.0",
    );
    let out = cosim().arg("run").arg(&s).output().unwrap(); // a child process: the abort kills only it
    assert_eq!(out.status.signal(), Some(6), "killed by SIGABRT: {:?}", out.status);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("during fmi2DoStep of instance `f` at t = 19.999000"),
        "names the call: {stderr}"
    );
    // A run that dies leaves its CSV under the `.part` name (never as a final results.csv).
    assert!(!d.path().join("a/results.csv").exists());
    let text = std::fs::read_to_string(d.path().join("a/.results.csv.part")).unwrap();
    assert!(text.lines().count() > 100, "rows were flushed before the abort");
    let mut last = -1.0;
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), 2, "row {i} is cut: {line:?}");
        if i > 0 {
            let t: f64 = fields[0].parse().unwrap();
            assert!(t > last && t < 20.0, "row {i}: t = {t}");
            last = t;
        }
    }
    assert!(text.ends_with('\n') || text.is_empty(), "the file ends with a whole row");
}

#[test]
fn an_fmu_error_stops_the_run_and_keeps_a_valid_csv() {
    let Some(faulty) = pythonfmu("Faulty") else { return };
    let d = tempfile::tempdir().unwrap();
    let s = common::one_instance_study(
        d.path(),
        "f",
        "f",
        &faulty,
        "stop = 1.0\nstep = 0.1",
        "[fmu.f.parameters]\nfail_at = 0.55\ncount = 3\nflag = true\nlabel = \"x\"",
    );
    let out = cosim().args(["run", "--fmu-logging"]).arg(&s).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("instance `f` at t = 0.5: fmi2DoStep returned"), "{stderr}");
    assert!(stderr.contains("deliberate failure at t = 0.6"), "the FMU's own message: {stderr}");
    let (h, rows) = read_csv(&d.path().join("f/results.csv"));
    assert_eq!(h, vec!["time", "f.t"]);
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[5], vec![0.5, 0.5]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("f/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    assert!(summary["error"].as_str().unwrap().contains("instance `f`"));
    // The same under --isolate: the flag reaches the case's process and its log comes back.
    let out = cosim()
        .args(["run", "--isolate", "--fmu-logging", "--out"])
        .arg(d.path().join("iso"))
        .arg(&s)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("case 0: ") && stderr.contains("deliberate failure at t = 0.6"), "{stderr}");
}

#[test]
fn sweep_results_do_not_depend_on_shards() {
    let (Some(ramp), Some(gain)) = (pythonfmu("Ramp"), pythonfmu("Gain")) else { return };
    let d = tempfile::tempdir().unwrap();
    let s = chain_study(d.path(), &ramp, &gain, "gauss-seidel", "sw");
    let mut text = std::fs::read_to_string(&s).unwrap();
    text.push_str("[sweep]\nmode = \"product\"\n[sweep.values]\n\"ramp.slope\" = [1.0, 2.0, 3.0]\n\"gain.k\" = [0.5, -1]\n");
    std::fs::write(&s, text).unwrap();
    let run = |args: &[&str], out: &str| {
        let o = cosim().arg("run").arg(&s).args(args).arg("--out").arg(d.path().join(out)).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    // One job only: pythonfmu's embedded interpreter crashes now and then when instances are
    // stepped from several threads at once. The parallel check runs on dahlquist.fmu (dahlquist.rs).
    run(&["--jobs", "1"], "j1");
    run(&["--shard", "1/2"], "sh");
    run(&["--shard", "2/2"], "sh");
    let t1 = std::fs::read_to_string(d.path().join("j1/sweep.csv")).unwrap();
    assert_eq!(t1.lines().count(), 7);
    for k in 0..6 {
        let a = std::fs::read(d.path().join(format!("j1/cases/{k:04}.csv"))).unwrap();
        let c = std::fs::read(d.path().join(format!("sh/cases/{k:04}.csv"))).unwrap();
        assert!(a == c, "case {k} differs");
    }
    // The shards' tables together are the whole table.
    let mut rows: Vec<String> = Vec::new();
    for s in ["sweep-shard-1-of-2.csv", "sweep-shard-2-of-2.csv"] {
        rows.extend(
            std::fs::read_to_string(d.path().join("sh").join(s)).unwrap().lines().skip(1).map(str::to_string),
        );
    }
    rows.sort_by_key(|r| r.split(',').next().unwrap().parse::<usize>().unwrap());
    assert_eq!(rows, t1.lines().skip(1).map(str::to_string).collect::<Vec<_>>());
    // Case 5 is slope 3, k = -1: final gain.y = -1 * 3 * 2.
    let last = t1.lines().last().unwrap();
    assert!(last.starts_with("5,\"ramp.slope=3.0,gain.k=-1\",completed,2,40,3,-1,"), "{last}");
    assert!(last.contains(",-6,"), "{last}");
}

#[test]
fn harness_drives_one_fmu_in_a_few_lines() {
    let Some(gain) = pythonfmu("Gain") else { return };
    assert!(common::python_in_process());
    use master::harness::{Harness, Signal};
    let mut h = Harness::new(&gain).unwrap();
    h.set("k", 2.0)
        .unwrap()
        .input("u", Signal::Table { points: vec![(0.0, 0.0), (1.0, 1.0)], linear: true })
        .unwrap();
    h.init(0.0, 0.25).unwrap();
    h.run_until(1.0).unwrap();
    // u is held over each step at its value at the step's start (0, 0.25, 0.5, 0.75), so
    // x = 0.25 * 1.5; y = k u sees u(1) = 1 at once (direct feedthrough).
    assert!((h.real("x").unwrap() - 0.375).abs() < 1e-12);
    assert!((h.real("y").unwrap() - 2.0).abs() < 1e-12);
    // Closures drive inputs too; unknown names are errors with a suggestion.
    let mut h2 = Harness::new(&gain).unwrap();
    h2.input_fn("u", |t| 10.0 * t).unwrap();
    h2.init(0.0, 0.5).unwrap();
    h2.run_until(1.0).unwrap();
    assert!((h2.real("x").unwrap() - 2.5).abs() < 1e-12);
    let e = h2.real("xx").unwrap_err().to_string();
    assert!(e.contains("did you mean `x`?"), "{e}");
    let e = h2.set("y", 1.0).unwrap_err().to_string();
    assert!(e.contains("cannot be set"), "{e}");
}

#[test]
fn cosim_test_reports_which_expectation_failed_when_and_by_how_much() {
    let Some(gain) = pythonfmu("Gain") else { return };
    let d = tempfile::tempdir().unwrap();
    let cases = d.path().join("cases.toml");
    std::fs::write(
        &cases,
        r#"[defaults]
step = 0.1
[[case]]
name = "ramp input"
parameters = { k = 2.0 }
inputs = { u = { ramp = 0.0, slope = 1.0 } }
[[case.expect]]
variable = "y"
time = 0.5
value = 1.0
tolerance = 1e-9
[[case.expect]]
variable = "x"
time = 1.0
value = 0.45
[[case]]
name = "step input"
inputs = { u = { step = 0.5, before = 0.0, after = 2.0 } }
[[case.expect]]
variable = "y"
time = 0.0
until = 0.4
value = 0.0
[[case.expect]]
variable = "y"
time = 0.6
value = 2.5
tolerance = 0.1
"#,
    )
    .unwrap();
    let out = cosim().arg("test").arg(&gain).arg(&cases).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(3), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("ok    ramp input (2 checks)"), "{stdout}");
    assert!(stdout.contains("FAIL  step input (1 of 6 checks failed)"), "{stdout}");
    assert!(
        stdout.contains("line 24: `y` at t = 0.6: got 2, expected 2.5 ± 0.1 (off by 5.000e-1)"),
        "{stdout}"
    );
    assert!(stdout.contains("1 passed, 1 failed"), "{stdout}");

    // A wrong variable name in the case file: exit 2 with file, line and a suggestion.
    std::fs::write(
        &cases,
        "[[case]]\nstep = 0.1\n[[case.expect]]\nvariable = \"yy\"\ntime = 0.1\nvalue = 0.0\n",
    )
    .unwrap();
    let out = cosim().arg("test").arg(&gain).arg(&cases).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("cases.toml:4:12") && stderr.contains("did you mean `y`?"), "{stderr}");
}

#[test]
fn check_and_info_on_a_third_party_fmu() {
    let Some(faulty) = pythonfmu("Faulty") else { return };
    let out = cosim().arg("check").arg(&faulty).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("smoke run: 10 steps"), "{stdout}");
    let out = cosim().arg("info").arg(&faulty).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(stdout.contains("model:      Faulty"), "{stdout}");
    assert!(stdout.lines().any(|l| l.starts_with("count") && l.contains("Integer")), "{stdout}");
}

/// An FMU holds an input at the value last set, so the master sets a connection group only
/// when its values changed: a constant source (Ramp's `y` at slope 0) reaches the Counter's `u`
/// in initialization and never again; a source that changes every step (Ramp's `n`) is set
/// every step, and every value arrives. Gauss-Seidel and Jacobi.
#[test]
fn inputs_are_set_only_when_their_values_change() {
    let (Some(ramp), Some(counter)) = (pythonfmu("Ramp"), pythonfmu("Counter")) else { return };
    let d = tempfile::tempdir().unwrap();
    for alg in ["gauss-seidel", "jacobi"] {
        let s = d.path().join(format!("{alg}.toml"));
        std::fs::write(
            &s,
            format!(
                r#"[experiment]
stop = 1.0
step = 0.05
algorithm = "{alg}"
[fmu.ramp]
path = "{}"
[fmu.ramp.parameters]
slope = 0
[fmu.counter]
path = "{}"
[connections]
"ramp.y" = "counter.u"
"ramp.n" = "counter.level"
[record]
variables = ["ramp.n", "counter.*"]
[output]
dir = "{alg}"
"#,
                ramp.display(),
                counter.display()
            ),
        )
        .unwrap();
        let out = cosim().arg("run").arg(&s).current_dir(d.path()).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let (h, rows) = read_csv(&d.path().join(alg).join("results.csv"));
        let (n, z) = (column(&h, &rows, "ramp.n"), column(&h, &rows, "counter.z"));
        let (sets_u, sets_level) =
            (column(&h, &rows, "counter.sets_u"), column(&h, &rows, "counter.sets_level"));
        let last = rows.len() - 1;
        assert_eq!(last, 20, "{alg}");
        // u: set in initialization (as often as it takes to settle), not once while stepping.
        assert!(sets_u[0] >= 1.0, "{alg}: u never set");
        assert_eq!(sets_u[last], sets_u[0], "{alg}: an unchanged u was set again");
        // level: each value arrives (Gauss-Seidel steps the ramp first: z = n; Jacobi: z is the
        // n of the step before), and it is set exactly when it differs from the one held (under
        // Jacobi the first step passes the n = 0 of initialization again: not set).
        let delivered: Vec<f64> =
            (0..=last).map(|k| if alg == "jacobi" { n[k.max(1) - 1] } else { n[k] }).collect();
        let changes = (1..=last).filter(|&k| delivered[k] != delivered[k - 1]).count();
        assert_eq!(sets_level[last] - sets_level[0], changes as f64, "{alg}");
        assert!(changes >= last - 1, "{alg}: the source changes every step");
        for k in 1..=last {
            assert_eq!(z[k], delivered[k], "{alg}, row {k}");
        }
    }
}

/// The adaptive algorithm on FMUs from another exporter (issue 29 item 4): two pythonfmu
/// `Oscillator` instances (tests/fmus/Oscillator.py, built with --handle-state) are the damped
/// two-mass oscillator of tests/tests/adaptive.rs, whose modal solution is exact. Fixed-step
/// Gauss-Seidel is first order; the adaptive error falls about sqrt(10) per 10x of tolerance
/// (local error O(H^2)), and at equal error it takes fewer FMU steps than the fixed step.
#[test]
fn the_adaptive_algorithm_on_pythonfmu_oscillators_beats_the_fixed_step() {
    let Some(fmu) = common::pythonfmu_with_state("Oscillator") else { return };
    let d = tempfile::tempdir().unwrap();
    const STOP: f64 = 20.0;
    let exact = |t: f64| {
        let damped = |w02: f64, c2: f64| {
            let z = c2 / 2.0;
            let wd = (w02 - z * z).sqrt();
            0.5 * (-z * t).exp() * ((wd * t).cos() + z / wd * (wd * t).sin())
        };
        let (q1, q2) = (damped(1.0, 0.4), damped(41.0, 4.4));
        (q1 + q2, q1 - q2)
    };
    let run = |name: &str, algorithm: &str, step: f64, atol: Option<f64>| -> (f64, f64) {
        let every = (0.1 / step).round() as i64;
        let mut text = format!(
            "[experiment]\nstop = {STOP}\nstep = {step}\nalgorithm = \"{algorithm}\"\norder = [\"a\", \"b\"]\n"
        );
        if let Some(a) = atol {
            text += &format!("[experiment.adaptive]\nrtol = 1e-9\natol = {a}\n");
        }
        for (n, x0) in [("a", 1.0), ("b", 0.0)] {
            text += &format!(
                "[fmu.{n}]\npath = \"{}\"\n[fmu.{n}.parameters]\nx0 = {x0}\nk = 1.0\nkc = 20.0\nc = 2.0\ncg = 0.4\n",
                fmu.display()
            );
        }
        text += "[connections]\n\"a.x\" = \"b.x_other\"\n\"a.v\" = \"b.v_other\"\n\"b.x\" = \"a.x_other\"\n\"b.v\" = \"a.v_other\"\n";
        text += &format!(
            "[record]\nvariables = [\"a.x\", \"b.x\"]\nevery = {every}\n[output]\ndir = \"{name}\"\n"
        );
        let p = d.path().join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = cosim().arg("run").arg(&p).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let (h, rows) = read_csv(&d.path().join(name).join("results.csv"));
        let (t, x1, x2) = (column(&h, &rows, "time"), column(&h, &rows, "a.x"), column(&h, &rows, "b.x"));
        let error = (0..t.len())
            .map(|k| {
                let (e1, e2) = exact(t[k]);
                (x1[k] - e1).abs().max((x2[k] - e2).abs())
            })
            .fold(0.0, f64::max);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.path().join(name).join("summary.json")).unwrap())
                .unwrap();
        let steps = s
            .get("coupling")
            .map_or(2.0 * s["steps"].as_f64().unwrap(), |c| c["fmu_steps"].as_f64().unwrap());
        (error, steps)
    };
    let (e_fixed, _) = run("fixed", "gauss-seidel", 0.01, None);
    let per_h = e_fixed / 0.01;
    let (e3, n3) = run("adaptive3", "adaptive", 0.1, Some(1e-3));
    let (e4, n4) = run("adaptive4", "adaptive", 0.1, Some(1e-4));
    let ratio = e3 / e4;
    assert!((2.2..4.5).contains(&ratio), "10x tighter gave {ratio:.2}x smaller, not about 3.2x");
    for (e, n) in [(e3, n3), (e4, n4)] {
        let fixed_steps = 2.0 * STOP / (e / per_h);
        println!(
            "pythonfmu oscillators: error {e:.3e} in {n} FMU steps, a fixed step needs {fixed_steps:.0}"
        );
        assert!(fixed_steps / n > 2.0, "only x{:.2} fewer FMU steps", fixed_steps / n);
    }
}
