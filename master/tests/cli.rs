//! The command line as a new user meets it (issue 16, item 6): exit codes, the warning about
//! inputs nothing drives, the suggestion for a qualified name inside an instance's table,
//! `cosim info` (ranges, readable numbers, `--json`), `cosim run-single`, and `cosim test`
//! (the README's example as written, `stop` enforced, Boolean values, `min`/`max` bounds, the
//! worst point of a failure). Uses the packed FMUs under target/fmu (skips when absent).

mod common;

use common::packed;

use std::path::Path;
use std::process::{Command, Output};

fn cosim(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn rows(csv: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let t = std::fs::read_to_string(csv).unwrap();
    let mut lines = t.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect())
}

// ---- cosim test -------------------------------------------------------------------------

/// `cosim test` on the packed dahlquist FMU with the case file `cases` (written to a temporary
/// `cases.toml`): its output and (stdout, stderr); `None` when the FMU is not packed.
fn test_cases(cases: &str) -> Option<(Output, (String, String))> {
    let fmu = packed("dahlquist")?;
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("cases.toml");
    std::fs::write(&file, cases).unwrap();
    let o = cosim(&[&"test", &fmu, &file]);
    let t = text(&o);
    Some((o, t))
}

/// The TOML block of master/README.md's "Test case files" section.
fn readme_cases() -> String {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = &readme[readme.find("## Test case files").unwrap()..];
    let start = section.find("```toml\n").unwrap() + 8;
    let end = start + section[start..].find("```").unwrap();
    section[start..end].to_string()
}

#[test]
fn the_readme_test_example_passes_as_written() {
    let Some((o, (out, err))) = test_cases(&readme_cases()) else { return };
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert!(
        out.contains("ok    decay (") && out.contains("ok    frozen (") && out.contains("2 passed, 0 failed"),
        "{out}"
    );
}

#[test]
fn an_expectation_after_stop_is_refused_before_running() {
    let Some((o, (out, err))) = test_cases(
        "[[case]]\nstep = 0.01\nstop = 1.0\n[[case.expect]]\nvariable = \"x\"\ntime = 0.5\nuntil = 2.0\nvalue = 1.0\n",
    ) else {
        return;
    };
    assert_eq!(o.status.code(), Some(2), "{out}{err}");
    assert!(err.contains("cases.toml:5:12") && err.contains("t = 2 is after the case's stop = 1"), "{err}");
}

#[test]
fn booleans_bounds_and_the_worst_point_of_a_failure() {
    // x = e^-t from 1: x >= 0.5 holds until t = ln 2 = 0.693, then fails at 31 of the 51 points
    // of [0.5, 1.0]; the worst is the last, x(1) = e^-1 = 0.368, off by 0.132.
    let Some((o, (out, err))) = test_cases(
        r#"[defaults]
step = 0.01
[[case]]
name = "bounds"
inputs = { frozen = false }
[[case.expect]]
variable = "frozen"
time = 0.0
value = false
[[case.expect]]
variable = "x"
time = 0.0
until = 0.5
min = 0.6
max = 1
[[case.expect]]
variable = "x"
time = 0.5
until = 1.0
min = 0.5
[[case.expect]]
variable = "x"
time = 1.0
max = 0.3
"#,
    ) else {
        return;
    };
    assert_eq!(o.status.code(), Some(3), "{out}{err}");
    assert!(out.contains("FAIL  bounds (32 of 104 checks failed)"), "{out}");
    assert!(
        out.contains(
            "line 16: `x` failed at 31 of 51 points in [0.5, 1], worst at t = 1: got 0.36787944117144"
        ),
        "{out}"
    );
    assert!(out.contains("expected >= 0.5 (off by 1.321e-1)"), "{out}");
    assert!(
        out.contains("line 21: `x` at t = 1: got 0.36787944117144")
            && out.contains("expected <= 0.3 (off by 6.788e-2)"),
        "{out}"
    );
    assert_eq!(out.matches("line ").count(), 2, "one line per failed expectation: {out}");
}

// ---- cosim info -------------------------------------------------------------------------

#[test]
fn info_shows_ranges_and_readable_numbers_and_json() {
    let Some(fmu) = packed("pins") else { return };
    let o = cosim(&[&"info", &fmu]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("default experiment: start 0 stop 4 step 0.001 tolerance -"), "{out}");
    assert!(!out.contains("Some("), "{out}");
    let header = out.lines().find(|l| l.starts_with("name ")).unwrap();
    assert!(header.contains(" min ") && header.contains(" max "), "{header}");
    let count = out.lines().find(|l| l.starts_with("count ")).unwrap();
    let cells: Vec<&str> = count.split_whitespace().collect();
    assert_eq!(&cells[..7], ["count", "parameter", "fixed", "Integer", "4", "1", "8"], "{count}");
    // `lead` > 0: the XML's min is f64::MIN_POSITIVE, shown as the open bound it stands for.
    let lead = out.lines().find(|l| l.starts_with("lead ")).unwrap();
    assert!(lead.contains(" > 0 ") && !lead.contains("e-308"), "{lead}");

    let o = cosim(&[&"info", &"--json", &fmu]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["model"], "pins");
    assert_eq!(v["defaultExperiment"]["stopTime"], 4.0);
    assert_eq!(v["defaultExperiment"]["tolerance"], serde_json::Value::Null);
    assert_eq!(v["coSimulation"]["canHandleVariableCommunicationStepSize"], true);
    let vars = v["variables"].as_array().unwrap();
    let count = vars.iter().find(|x| x["name"] == "count").unwrap();
    assert_eq!(
        (count["start"].clone(), count["min"].clone(), count["max"].clone()),
        (4.into(), 1.0.into(), 8.0.into())
    );
    let inserted = vars.iter().find(|x| x["name"] == "inserted").unwrap();
    assert_eq!(inserted["causality"], "output");
    assert_eq!(inserted["type"], "Boolean");
}

// ---- study checks -----------------------------------------------------------------------

fn flagship_spec(extra: &str) -> master::Result<master::system::SystemSpec> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("studies/flagship.toml")).unwrap();
    let text = text.split("[sweep]").next().unwrap().to_string() + extra;
    let s = master::study::Study::parse(&text, &root.join("studies/flagship-test.toml"))?;
    let mds = s.model_descriptions()?;
    s.spec(&mds, &[])
}

#[test]
fn inputs_that_nothing_drives_are_listed_in_one_warning() {
    if packed("rotor").is_none() {
        return;
    }
    let spec = flagship_spec("").unwrap();
    let w: Vec<&String> = spec.warnings.iter().filter(|w| w.contains("neither connected")).collect();
    assert_eq!(w.len(), 1, "{:?}", spec.warnings);
    assert!(
        w[0].ends_with(
            "23 inputs neither connected nor given a value keep their start value: rotor: \
             drive.speed_set = 0, pin[5..8].protrusion = 0, load.fx = 0, load.fy = 0; pins: \
             pin[1..8].target = 0, pin[5..8].force = 0, pin[5..8].slips = 0"
        ),
        "{}",
        w[0]
    );
}

#[test]
fn a_qualified_name_inside_an_instance_table_gets_the_right_hint() {
    if packed("rotor").is_none() {
        return;
    }
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/flagship.toml"))
            .unwrap()
            .replace("\"drive.torque\" = 0.03378703", "\"rotor.drive.torque\" = 0.03378703");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/x.toml");
    let s = master::study::Study::parse(&text, &root).unwrap();
    let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
    assert!(e.contains("has no variable `rotor.drive.torque`"), "{e}");
    assert!(e.contains("without the instance") && e.contains("write `\"drive.torque\"`"), "{e}");
    assert!(!e.contains("did you mean `rotor.drive.torque`"), "{e}");
    // A near miss inside the table is suggested as it must be written there, unqualified.
    let text = text.replace("\"rotor.drive.torque\"", "\"drive.torqe\"");
    let s = master::study::Study::parse(&text, &root).unwrap();
    let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
    assert!(e.contains("did you mean `drive.torque`?"), "{e}");
}

// ---- cosim run-single -------------------------------------------------------------------

/// `cosim run-single FMU --stop 1 --step 0.01 ARGS... --out OUT`.
fn run_single_1s(fmu: &Path, args: &[&str], out: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    c.arg("run-single").arg(fmu).args(["--stop", "1", "--step", "0.01"]).args(args).arg("--out").arg(out);
    c.output().unwrap()
}

#[test]
fn run_single_writes_the_csv_a_study_writes() {
    let Some(fmu) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let single = d.path().join("single");
    let o = run_single_1s(&fmu, &["--set", "k=2", "--set", "label=hello world"], &single);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert!(out.contains("dahlquist: completed at t = 1 after 100 steps"), "{out}");
    let (header, data) = rows(&single.join("results.csv"));
    assert_eq!(header, ["time", "dahlquist.x", "dahlquist.steps"]);
    assert_eq!(data.len(), 101);
    assert!((data[100][1] - (-2.0f64).exp()).abs() < 1e-12, "{:?}", data[100]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");

    // The same run as a study file gives the same bytes.
    let study = d.path().join("dahlquist.toml");
    std::fs::write(
        &study,
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.dahlquist]\npath = \"{}\"\n[fmu.dahlquist.parameters]\nk = 2\nlabel = \"hello world\"\n[output]\ndir = \"study\"\n",
            fmu.display()
        ),
    )
    .unwrap();
    let o = cosim(&[&"run", &study]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(
        std::fs::read(single.join("results.csv")).unwrap(),
        std::fs::read(d.path().join("study/results.csv")).unwrap()
    );

    // Recorded variables and decimation (the last point is always written).
    let dec = d.path().join("dec");
    let o = run_single_1s(&fmu, &["--record", "x", "--every", "30"], &dec);
    assert!(o.status.success(), "{}", text(&o).1);
    let (header, data) = rows(&dec.join("results.csv"));
    assert_eq!(header, ["time", "dahlquist.x"]);
    let times: Vec<f64> = data.iter().map(|r| (r[0] * 100.0).round() / 100.0).collect();
    assert_eq!(times, [0.0, 0.3, 0.6, 0.9, 1.0]);
}

#[test]
fn run_single_exit_codes() {
    let Some(fmu) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    // 2: a missing FMU, an unknown variable (with a suggestion), a bad value.
    let o = cosim(&[&"run-single", &d.path().join("none.fmu")]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    let o = cosim(&[&"run-single", &fmu, &"--set", &"kk=2", &"--out", &d.path().join("a")]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cosim run-single: FMU instance `dahlquist` has no variable `kk` (did you mean `k`?)"),
        "{err}"
    );
    let o = cosim(&[&"run-single", &fmu, &"--set", &"k=true", &"--out", &d.path().join("b")]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    let o = cosim(&[&"run-single", &fmu, &"--set", &"k", &"--out", &d.path().join("c")]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    // 2: a value outside the FMU's declared range (k >= 0) is refused before instantiating.
    let o = cosim(&[&"run-single", &fmu, &"--set", &"k=-1", &"--out", &d.path().join("e")]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(text(&o).1.contains("`dahlquist.k` = -1 is outside its range [0, inf]"), "{:?}", text(&o));
    // 2: NaN, which no range comparison catches, is refused before instantiating (issue 32
    // item 8; the FMU refused it at initialization before, exit 1).
    let o = cosim(&[&"run-single", &fmu, &"--set", &"k=nan", &"--out", &d.path().join("e2")]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(text(&o).1.contains("`dahlquist.k` = NaN is not a finite number"), "{:?}", text(&o));
    // 4: the results cannot be written.
    let o = cosim(&[&"run-single", &fmu, &"--out", &"/dev/null/x"]);
    assert_eq!(o.status.code(), Some(4), "{:?}", text(&o));
    // 2: command-line usage.
    let o = cosim(&[&"run-single", &fmu, &"--stop", &"soon"]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
}

#[test]
fn quiet_silences_warnings_and_verbose_keeps_them() {
    let Some(fmu) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let o = cosim(&[&"run-single", &fmu, &"--out", &d.path().join("a")]);
    let (_, err) = text(&o);
    assert!(err.contains("warning: cosim run-single: 2 inputs neither connected nor given a value keep their start value: dahlquist: u = 0, frozen = false"), "{err}");
    let o = cosim(&[&"-q", &"run-single", &fmu, &"--out", &d.path().join("b")]);
    assert!(o.status.success());
    assert_eq!(text(&o).1, "", "-q: nothing on stderr");
    let o = cosim(&[
        &"run-single",
        &fmu,
        &"--set",
        &"u=1",
        &"--set",
        &"frozen=true",
        &"--out",
        &d.path().join("c"),
    ]);
    assert!(!text(&o).1.contains("neither connected"), "{:?}", text(&o));
}

/// The project FMUs declare every parameter's static range in their XML (issue 16 item 5), so a
/// study value outside it stops `cosim run` and `cosim check STUDY` before anything is instantiated,
/// with the file, line and column and exit 2: an open `> 0` (m = 0), a closed end (wall.mu > 10)
/// and a choice (drive.mode 3).
#[test]
fn out_of_range_parameters_of_the_project_fmus_are_refused_with_their_line() {
    let Some(rotor) = packed("rotor") else { return };
    for (line, name) in [
        ("m = 0.0", "rotor.m"),
        ("\"wall.mu\" = 10.5", "rotor.wall.mu"),
        ("\"drive.mode\" = 3", "rotor.drive.mode"),
    ] {
        let d = tempfile::tempdir().unwrap();
        let study = d.path().join("s.toml");
        let body = format!(
            "[experiment]\nstop = 0.01\nstep = 1e-3\n[fmu.rotor]\npath = \"{}\"\n[fmu.rotor.parameters]\n{line}\n",
            rotor.display()
        );
        std::fs::write(&study, body).unwrap();
        for args in [
            &[&"run" as &dyn AsRef<std::ffi::OsStr>, &study, &"--out", &d.path().join("out")][..],
            &[&"check", &study],
        ] {
            let o = cosim(args);
            let cmd = args[0].as_ref().to_string_lossy();
            let (_, err) = text(&o);
            assert_eq!(o.status.code(), Some(2), "{cmd} {line}: {err}");
            assert!(err.contains("s.toml:7:") && err.contains(&format!("`{name}` =")), "{cmd}: {err}");
            assert!(err.contains("is outside its range"), "{cmd}: {err}");
        }
        assert!(!d.path().join("out/results.csv").exists(), "{line}: a run started");
    }
    // The study as shipped passes.
    let flagship = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies/flagship.toml");
    let o = cosim(&[&"check", &flagship]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert!(text(&o).0.contains("[ ok ]"), "{:?}", text(&o));
}
