//! Sweeps and runs at their limits: counts that would overflow, steps below the time
//! resolution, a million-case sweep sharded to a few cases, absurd --jobs, names that would
//! break the CSV, and the ensembles' own study-file errors. Runs that could hang or abort are
//! child processes of the `cosim` binary.

mod common;

use master::error::Error;
use master::study::Study;
use std::path::{Path, PathBuf};
use std::process::Command;

fn dahlquist() -> Option<PathBuf> {
    common::packed("dahlquist")
}

const VARS: &str = r#"
<ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
<ScalarVariable name="count" valueReference="1" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
<ScalarVariable name="y" valueReference="2" causality="output"><Real/></ScalarVariable>
<ScalarVariable name="e" valueReference="3" causality="parameter" variability="fixed"><Real start="0.5" min="0.000001" max="1"/></ScalarVariable>
"#;

fn fake(dir: &Path) -> PathBuf {
    common::fake_fmu(dir, "m", VARS)
}

/// Loads and checks a study of `body` (after an [experiment] and instance `a` of `fmu`).
fn check(dir: &Path, fmu: &Path, experiment: &str, body: &str) -> master::Result<Study> {
    let p = dir.join("s.toml");
    std::fs::write(&p, format!("[experiment]\n{experiment}\n[fmu.a]\npath = \"{}\"\n{body}", fmu.display()))
        .unwrap();
    let mut s = Study::load(&p)?;
    let mds = s.model_descriptions()?;
    s.check_sweep(&mds)?;
    s.spec(&mds, &s.case(0).values)?;
    Ok(s)
}

/// `[fmu.i0]` .. `[fmu.i{n-1}]`, each an instance of `fmu`.
fn instances(fmu: &Path, n: usize) -> String {
    (0..n).map(|i| format!("[fmu.i{i}]\npath = \"{}\"\n", fmu.display())).collect()
}

fn message(r: master::Result<Study>) -> String {
    match r {
        Err(Error::File(f)) => f.to_string(),
        Err(e) => panic!("expected a located error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn a_sweep_whose_count_overflows_is_refused_not_run_as_zero_cases() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    // 16 instances x 16 values = 2^64 cases, which wraps to 0 in a usize product.
    let mut body = instances(&fmu, 16);
    body.push_str("[sweep.values]\n");
    let vals: Vec<String> = (0..16).map(|v| format!("{v}.0")).collect();
    for i in 0..16 {
        body.push_str(&format!("\"i{i}.k\" = [{}]\n", vals.join(", ")));
    }
    let m = message(check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", &body));
    assert!(m.contains("more than 1000000"), "{m}");
}

#[test]
fn a_bad_name_in_a_million_case_sweep_fails_at_once() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let vals: Vec<String> = (0..1000).map(|v| format!("{v}.0")).collect();
    let body = format!("[sweep.values]\n\"a.k\" = [{0}]\n\"a.kk\" = [{0}]\n", vals.join(", "));
    let t = std::time::Instant::now();
    let m = message(check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", &body));
    assert!(m.contains("no variable `kk`"), "{m}");
    assert!(t.elapsed().as_secs_f64() < 5.0, "checking took {:?}", t.elapsed());
    // A bad value deep in a list fails the same way.
    let body = "[sweep.values]\n\"a.count\" = [1, 2, 3, 4.5]\n";
    let m = message(check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", body));
    assert!(m.contains("4.5") && m.contains("Integer"), "{m}");
}

#[test]
fn steps_below_the_time_resolution_or_too_many_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    for (exp, want) in [
        ("stop = 1.0\nstep = 5e-324", "below the time resolution"),
        ("stop = 1.0\nstep = 1e-300", "below the time resolution"),
        ("start = 1e16\nstop = 2e16\nstep = 1.0", "below the time resolution"),
        ("stop = 1e5\nstep = 5e-5", "more than 1e9"),
    ] {
        let m = message(check(d.path(), &fmu, exp, ""));
        assert!(m.contains(want), "{exp}: {m}");
        assert!(m.contains("s.toml:"), "{m}");
    }
    // A fine step on a short run is fine.
    check(d.path(), &fmu, "stop = 1e-3\nstep = 1e-9", "").unwrap();
}

#[test]
fn instance_names_that_would_break_the_csv_or_look_alike_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    for name in ["\"a\\nb\"", "\"caf\u{e9}\"", "\"cafe\u{301}\"", "\"1a\"", "\"a b\""] {
        let p = d.path().join("n.toml");
        std::fs::write(
            &p,
            format!("[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.{name}]\npath = \"{}\"\n", fmu.display()),
        )
        .unwrap();
        let m = match Study::load(&p) {
            Err(Error::File(f)) => f.to_string(),
            other => panic!("{name}: expected a located error, got {other:?}"),
        };
        assert!(m.contains("ASCII identifier"), "{name}: {m}");
    }
}

#[test]
fn ensemble_study_errors_name_the_line() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let ex = "stop = 1.0\nstep = 0.1";
    for (body, want) in [
        ("[sweep]\nmode = \"monte-carlo\"\n[sweep.random]\n\"a.k\" = { uniform = [0, 1] }\n", "needs sweep.samples"),
        ("[sweep]\nmode = \"sobol\"\nsamples = 100000\n[sweep.random]\n\"a.k\" = { uniform = [0, 1] }\n", "2 to 65536"),
        ("[sweep]\nmode = \"monte-carlo\"\nsamples = 4\n", "needs a [sweep.random]"),
        ("[sweep]\nsamples = 4\n[sweep.values]\n\"a.k\" = [1.0]\n", "for the random modes"),
        ("[sweep]\nmode = \"latin-hypercube\"\nsamples = 4\n[sweep.random]\n\"a.k\" = { normal = [0, -1] }\n", "s.toml:10:"),
        ("[sweep]\nmode = \"monte-carlo\"\nsamples = 4\n[sweep.random]\n\"a.kk\" = { uniform = [0, 1] }\n", "no variable `kk`"),
        ("[sweep]\nmode = \"montecarlo\"\n", "did you mean `monte-carlo`"),
        (
            "[sweep]\nmode = \"monte-carlo\"\nsamples = 3\n[[sweep.case]]\nname = \"p\"\nvalues = { \"a.k\" = 2.0 }\n[sweep.random]\n\"a.k\" = { uniform = [0, 1] }\n",
            "is random and also set by the point on line",
        ),
        (
            "[sweep]\nmode = \"monte-carlo\"\nsamples = 600000\n[sweep.values]\n\"a.count\" = [1, 2]\n[sweep.random]\n\"a.k\" = { uniform = [0, 1] }\n",
            "more than 1000000",
        ),
    ] {
        let m = message(check(d.path(), &fmu, ex, body));
        assert!(m.contains(want), "{body}\n-> {m}");
    }
}

#[test]
fn an_ensemble_at_explicit_points_draws_the_same_samples_at_each() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let s = check(
        d.path(),
        &fmu,
        "stop = 1.0\nstep = 0.1",
        "[fmu.a.parameters]\nk = 2.0\n[sweep]\nmode = \"monte-carlo\"\nsamples = 3\nseed = 4\n\
         [[sweep.case]]\nname = \"one\"\nvalues = { \"a.count\" = 1 }\n[[sweep.case]]\nname = \"two\"\nvalues = { \"a.count\" = 2 }\n\
         [sweep.random]\n\"a.k\" = { perturb = 0.5 }\n",
    )
    .unwrap();
    let sw = s.sweep.as_ref().unwrap();
    assert_eq!(sw.len(), 6);
    // Explicit cases without a random design: one case each.
    let c = check(
        d.path(),
        &fmu,
        "stop = 1.0\nstep = 0.1",
        "[sweep]\nmode = \"cases\"\n[[sweep.case]]\nname = \"x\"\n[[sweep.case]]\nname = \"y\"\nvalues = { \"a.k\" = 3.0 }\n[[sweep.case]]\n",
    )
    .unwrap();
    assert_eq!(c.case_count(), 3);
    assert_eq!((0..3).map(|k| c.case(k).name).collect::<Vec<_>>(), ["x", "y", "case-3"]);
    assert_eq!(sw.grid_columns(), vec!["point".to_string()]);
    let k = |c: usize| {
        s.case(c).values.iter().find(|a| a.name.value == "a.k").unwrap().value.value.as_float().unwrap()
    };
    for j in 0..3 {
        assert_eq!(k(j), k(3 + j));
        // perturb: around the study's value k = 2, within 0.5.
        assert!((k(j) - 2.0).abs() <= 0.5);
    }
    assert_eq!(s.case(4).name, "two,sample=1");
    assert_eq!(sw.grid_point(4), (1, vec!["two".to_string()]));
}

/// Peak resident memory of `cosim` run as a child, in KiB.
fn run_measured(args: &[&str], cwd: &Path) -> (std::process::Output, i64) {
    let out = Command::new(env!("CARGO_BIN_EXE_cosim")).args(args).current_dir(cwd).output().unwrap();
    // SAFETY: rusage is plain integers, for which all-zero bytes are a valid value.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes into the struct we own; RUSAGE_CHILDREN covers the waited child.
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru) };
    (out, ru.ru_maxrss)
}

#[test]
fn a_shard_of_a_million_case_sweep_builds_only_its_cases() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let vals: Vec<String> = (0..1000).map(|v| format!("{}.0", 1 + v)).collect();
    std::fs::write(
        d.path().join("big.toml"),
        format!(
            "[experiment]\nstop = 0.1\nstep = 0.01\n[fmu.a]\npath = \"{fmu}\"\n[output]\ndir = \"out\"\n\
             [sweep.values]\n\"a.k\" = [{vals}]\n\"a.x0\" = [{vals}]\n",
            fmu = fmu.display(),
            vals = vals.join(", ")
        ),
    )
    .unwrap();
    let (out, rss_kib) = run_measured(&["run", "big.toml", "--shard", "1/100000"], d.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = std::fs::read_to_string(d.path().join("out/sweep-shard-1-of-100000.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + 10, "{table}");
    // Up front, the million specs took 1.27 GB; lazily, a few MiB over the binary.
    assert!(rss_kib < 100 * 1024, "{rss_kib} KiB resident");
}

#[test]
fn jobs_beyond_a_few_per_cpu_are_capped_with_a_warning() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("s.toml"),
        format!(
            "[experiment]\nstop = 0.1\nstep = 0.01\n[fmu.a]\npath = \"{}\"\n[output]\ndir = \"out\"\n\
             [sweep.values]\n\"a.k\" = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0]\n",
            fmu.display()
        ),
    )
    .unwrap();
    let (out, _) = run_measured(&["run", "s.toml", "--jobs", "20000"], d.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--jobs 20000 capped at"), "{err}");
    assert_eq!(std::fs::read_dir(d.path().join("out/cases")).unwrap().count(), 40);
}

#[test]
fn more_explicit_cases_than_the_limit_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let mut text = format!(
        "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.a]\npath = \"{}\"\n[sweep]\nmode = \"cases\"\n",
        fmu.display()
    );
    text.push_str(&"[[sweep.case]]\n".repeat(1_000_001));
    std::fs::write(d.path().join("many.toml"), text).unwrap();
    let (out, rss_kib) = run_measured(&["run", "many.toml"], d.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the sweep has 1000001 cases, more than 1000000"), "{err}");
    // The TOML itself is parsed whole (0.3 GB here); nothing is built per case beyond it.
    assert!(rss_kib < 700 * 1024, "{rss_kib} KiB");
}

#[test]
fn values_outside_the_fmus_range_are_refused_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let ex = "stop = 1.0\nstep = 0.1";
    for (body, want) in [
        ("[fmu.a.parameters]\ne = 1.5\n", "s.toml:7:5: `a.e` = 1.5 is outside its range [1e-6, 1]"),
        ("[sweep.values]\n\"a.e\" = [0.5, 0.0]\n", "`a.e` = 0 is outside its range"),
        (
            "[sweep]\nmode = \"monte-carlo\"\nsamples = 50\n[sweep.random]\n\"a.e\" = { uniform = [0.5, 1.2] }\n",
            "sweep.random, run",
        ),
    ] {
        let m = match check(d.path(), &fmu, ex, body) {
            Err(Error::File(f)) => f.to_string(),
            other => panic!("{body}: expected a located error, got {:?}", other.map(|_| ())),
        };
        assert!(m.contains(want), "{body}\n-> {m}");
    }
    // Inside the range, and a distribution whose support is inside it, are fine.
    check(d.path(), &fmu, ex, "[fmu.a.parameters]\ne = 1.0\n").unwrap();
    check(
        d.path(),
        &fmu,
        ex,
        "[sweep]\nmode = \"latin-hypercube\"\nsamples = 50\n[sweep.random]\n\"a.e\" = { uniform = [0.1, 0.9] }\n",
    )
    .unwrap();
}

#[test]
fn a_sobol_design_beyond_the_sequences_dimensions_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    // 65 instances x 2 variables = 130 > 128 (A and B need 2 k of sobol_burley's 256).
    let mut body = instances(&fmu, 65);
    body.push_str("[sweep]\nmode = \"sobol\"\nsamples = 2\n[sweep.random]\n");
    for i in 0..65 {
        body.push_str(&format!(
            "\"i{i}.k\" = {{ uniform = [0, 1] }}\n\"i{i}.e\" = {{ uniform = [0.1, 0.9] }}\n"
        ));
    }
    let m = message(check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", &body));
    assert!(m.contains("at most 128 random variables, not 130"), "{m}");
}

/// An isolated child checks the draws of its own case only (issue 32 item 12: each child
/// checked every draw of the design, so isolation cost grew as the square of the cases): a
/// design with one draw out of `e`'s range [1e-6, 1] is refused as a whole, and checked for one
/// good case alone it passes.
#[test]
fn a_child_checks_only_its_own_draws() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let body = "[sweep]\nmode = \"monte-carlo\"\nsamples = 50\nseed = 1\n[sweep.random]\n\"a.e\" = { uniform = [0.5, 1.02] }\n";
    let p = d.path().join("s.toml");
    std::fs::write(
        &p,
        format!("[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.a]\npath = \"{}\"\n{body}", fmu.display()),
    )
    .unwrap();
    let mut s = Study::load(&p).unwrap();
    let mds = s.model_descriptions().unwrap();
    let e = s.clone().check_sweep(&mds).unwrap_err().to_string();
    assert!(e.contains("sweep.random, run"), "{e}");
    let good = (0..s.case_count())
        .find(|&k| s.case(k).values.iter().all(|a| a.value.value.as_float().is_some_and(|x| x <= 1.0)))
        .expect("a case whose draw is in range");
    s.check_sweep_for(&mds, Some(good)).unwrap();
}

/// A grid and named cases give their product (issue 30): every case at every grid point, in
/// that order, named `case,variable=value`, for a plain sweep and as an ensemble's points; a
/// case that sets a grid variable is refused with its line.
#[test]
fn a_grid_and_named_cases_give_their_product() {
    let d = tempfile::tempdir().unwrap();
    let fmu = fake(d.path());
    let cases = "[[sweep.case]]\nname = \"one\"\nvalues = { \"a.count\" = 1 }\n[[sweep.case]]\nname = \"two\"\nvalues = { \"a.count\" = 2 }\n";
    let s = check(
        d.path(),
        &fmu,
        "stop = 1.0\nstep = 0.1",
        &format!("[sweep]\n[sweep.values]\n\"a.k\" = [3.0, 4.0, 5.0]\n{cases}"),
    )
    .unwrap();
    let names: Vec<String> = (0..s.case_count()).map(|k| s.case(k).name).collect();
    assert_eq!(
        names,
        ["one,a.k=3.0", "one,a.k=4.0", "one,a.k=5.0", "two,a.k=3.0", "two,a.k=4.0", "two,a.k=5.0"]
    );
    let get =
        |k: usize, n: &str| s.case(k).values.iter().find(|a| a.name.value == n).unwrap().value.value.clone();
    assert_eq!((get(4, "a.count").as_integer(), get(4, "a.k").as_float()), (Some(2), Some(4.0)));
    // An ensemble over the product: 6 points x 3 samples.
    let e = check(
        d.path(),
        &fmu,
        "stop = 1.0\nstep = 0.1",
        &format!(
            "[sweep]\nmode = \"monte-carlo\"\nsamples = 3\nseed = 1\n[sweep.values]\n\"a.k\" = [3.0, 4.0, 5.0]\n{cases}\
             [sweep.random]\n\"a.e\" = {{ uniform = [0.1, 0.9] }}\n"
        ),
    )
    .unwrap();
    assert_eq!(e.case_count(), 18);
    assert_eq!(e.case(16).name, "two,a.k=5.0,sample=1");
    assert_eq!(e.sweep.as_ref().unwrap().grid_point(16), (5, vec!["two,a.k=5.0".to_string()]));
    // A case may not set what the grid sweeps.
    let bad = "[sweep]\n[sweep.values]\n\"a.k\" = [3.0, 4.0]\n[[sweep.case]]\nname = \"x\"\nvalues = { \"a.k\" = 1.0 }\n";
    let Err(Error::File(f)) = check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", bad) else {
        panic!("a case setting a grid variable was accepted")
    };
    assert!(f.message.contains("case `x` sets `a.k`, which the grid (line 8) sweeps"), "{f}");
    assert_eq!(f.line, 11, "{f}");
    // The product counts against the case limit: 1001 cases x 1000 values.
    let values: Vec<String> = (0..1000).map(|v| format!("{v}.0")).collect();
    let cases: String = (0..1001).map(|i| format!("[[sweep.case]]\nname = \"c{i}\"\n")).collect();
    let big = format!("[sweep]\n[sweep.values]\n\"a.k\" = [{}]\n{cases}", values.join(", "));
    let m = message(check(d.path(), &fmu, "stop = 1.0\nstep = 0.1", &big));
    assert!(m.contains("1001 cases x 1000 grid points is more than 1000000 cases"), "{m}");
    // An explicit product needs its grid.
    let m = message(check(
        d.path(),
        &fmu,
        "stop = 1.0\nstep = 0.1",
        "[sweep]\nmode = \"product\"\n[[sweep.case]]\nname = \"x\"\n",
    ));
    assert!(m.contains("the sweep has no [sweep.values]"), "{m}");
}
