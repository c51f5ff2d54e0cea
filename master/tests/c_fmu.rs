//! An FMU from another exporter: a minimal C FMU compiled here with gcc, which returns
//! fmi2Fatal mid-run. The master must stop, name the instance, the time and the FMU's own
//! message, and leave the rows recorded before the fault complete and valid.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const XML: &str = include_str!("fmus/fatal.xml");

/// Compile tests/fmus/fatal.c into a `.fmu`, or `None` when gcc is absent.
fn fatal_fmu(dir: &Path) -> Option<PathBuf> {
    c_fmu(dir, "fatal", XML)
}

/// Compile tests/fmus/`name`.c into `dir/name.fmu` with the model description `xml` (its
/// modelIdentifier must be `name`), or `None` when gcc is absent.
fn c_fmu(dir: &Path, name: &str, xml: &str) -> Option<PathBuf> {
    common::c_fmu(dir, name, xml, &[])
}

/// tests/fmus/ends_early.c: ends with fmi2Discard + fmi2Terminated at `end_at`.
const ENDS_EARLY_XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ends_early" guid="{ends-early-c-fmu}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="ends_early" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="end_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="phase" valueReference="0" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="3"/><Unknown index="4"/></Outputs></ModelStructure>
</fmiModelDescription>
"#;

/// tests/fmus/fixed_step.c: refuses a step other than its first.
const FIXED_STEP_XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fixed_step" guid="{fixed-step-c-fmu}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="fixed_step" canHandleVariableCommunicationStepSize="false"/>
  <LogCategories><Category name="logStatusError"/></LogCategories>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="3"/></Outputs></ModelStructure>
</fmiModelDescription>
"#;

/// Runs `cosim run` on a study of one instance `f` of `fmu` with the `[experiment]` and
/// extra TOML given; returns (exit code, stderr, the CSV's rows as text fields).
fn run_one(dir: &Path, fmu: &Path, experiment: &str, extra: &str) -> (Option<i32>, String, Vec<Vec<String>>) {
    let study = common::one_instance_study(dir, "out", "f", fmu, experiment, extra);
    let out = Command::new(env!("CARGO_BIN_EXE_cosim")).arg("run").arg(&study).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let rows = match std::fs::read(dir.join("out/results.csv")) {
        Ok(bytes) => csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(&bytes[..])
            .records()
            .map(|r| r.unwrap().iter().map(str::to_string).collect())
            .collect(),
        Err(_) => Vec::new(),
    };
    (out.status.code(), stderr, rows)
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap()
}

/// tests/fmus/ends_early.c run from 0 to 1 s in steps of 0.1, ending at `end_at`, with the
/// `[record]` lines `record`; the run must end cleanly. `None` when gcc is absent.
struct EndsEarly {
    dir: tempfile::TempDir,
    fmu: PathBuf,
    rows: Vec<Vec<String>>,
}

fn ends_early(end_at: f64, record: &str) -> Option<EndsEarly> {
    let dir = tempfile::tempdir().unwrap();
    let fmu = c_fmu(dir.path(), "ends_early", ENDS_EARLY_XML)?;
    let extra = format!("[fmu.f.parameters]\nend_at = {end_at}\n[record]\n{record}");
    let (code, stderr, rows) = run_one(dir.path(), &fmu, "stop = 1.0\nstep = 0.1", &extra);
    assert_eq!(code, Some(0), "{stderr}");
    Some(EndsEarly { dir, fmu, rows })
}

/// Stair's case: the FMU ends between two communication points. The run ends at its
/// fmi2LastSuccessfulTime (0.55), the last row is labelled with it and holds the values the FMU
/// reached there (as fmpy records them), and the summary says terminated at 0.55.
#[test]
fn an_fmu_that_terminates_between_points_ends_the_run_at_its_last_successful_time() {
    let Some(EndsEarly { dir: d, rows, .. }) = ends_early(0.55, "variables = [\"f.t\", \"f.steps\"]") else {
        return;
    };
    assert_eq!(rows.len(), 7, "t = 0 .. 0.5 and 0.55: {rows:?}");
    let last = rows.last().unwrap();
    assert_eq!((num(&last[0]), num(&last[1]), num(&last[2])), (0.55, 0.55, 6.0), "{rows:?}");
    for r in &rows {
        assert!((num(&r[0]) - num(&r[1])).abs() < 1e-12, "a row labelled with another time: {r:?}");
    }
    let s = summary(d.path());
    assert_eq!(s["status"], "terminated");
    assert_eq!(s["terminated_by"], "f");
    assert_eq!(s["end_time"], 0.55);
    assert_eq!(s["steps"], 6);
}

/// Stair as fmpy runs it: the last step reaches its point in full and the FMU says terminated
/// there; the run ends at that point (not one step before), with one row for it.
#[test]
fn an_fmu_that_terminates_on_a_point_ends_the_run_there() {
    let Some(EndsEarly { dir: d, rows, .. }) = ends_early(0.6, "variables = [\"f.t\"]") else { return };
    let times: Vec<f64> = rows.iter().map(|r| num(&r[0])).collect();
    assert_eq!(times.len(), 7, "{times:?}");
    assert!((times[6] - 0.6).abs() < 1e-15 && (num(&rows[6][1]) - 0.6).abs() < 1e-15, "{rows:?}");
    assert_eq!(summary(d.path())["steps"], 6);
}

/// With decimation, the last row is still written at the time the FMU reached, with its
/// values there: no value of t = 0.55 labelled with an earlier point.
#[test]
fn a_decimated_run_that_ends_early_labels_its_last_row_with_the_end_time() {
    let Some(EndsEarly { rows, .. }) = ends_early(0.55, "variables = [\"f.t\"]\nevery = 3") else { return };
    let got: Vec<(f64, f64)> = rows.iter().map(|r| (num(&r[0]), num(&r[1]))).collect();
    assert_eq!(got.len(), 3, "{got:?}");
    assert_eq!(got[0], (0.0, 0.0));
    assert!((got[1].0 - 0.3).abs() < 1e-12 && (got[1].1 - got[1].0).abs() < 1e-12, "{got:?}");
    assert_eq!(got[2], (0.55, 0.55));
}

/// A String output is recorded as text, quoted where CSV needs it (its value has a comma and
/// quotes), and follows the FMU's value; a CSV reader gives the text back.
#[test]
fn a_string_output_is_recorded_as_quoted_text() {
    let Some(EndsEarly { dir: d, fmu, rows }) = ends_early(0.3, "variables = [\"f.phase\", \"f.t\"]") else {
        return;
    };
    let phases: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(phases.first(), Some(&"running, \"ok\""), "{rows:?}");
    assert_eq!(phases.last(), Some(&"ended"), "{rows:?}");
    assert!(rows.iter().all(|r| r.len() == 3), "{rows:?}");
    let text = std::fs::read_to_string(d.path().join("out/results.csv")).unwrap();
    assert!(text.contains(",\"running, \"\"ok\"\"\","), "RFC 4180 quoting: {text}");
    // By default every output but the String one (a sweep would give it NaN final values).
    let d2 = tempfile::tempdir().unwrap();
    let (code, stderr, rows) = run_one(d2.path(), &fmu, "stop = 0.2\nstep = 0.1", "");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(rows.iter().all(|r| r.len() == 3 && !r.iter().any(|c| c.starts_with("running"))), "{rows:?}");
}

/// The harness (`cosim test`) ends a case at the FMU's last successful time too.
#[test]
fn the_harness_ends_at_the_last_successful_time() {
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = c_fmu(d.path(), "ends_early", ENDS_EARLY_XML) else { return };
    let mut h = master::harness::Harness::new(&fmu).unwrap();
    h.set("end_at", 0.55).unwrap();
    h.init(0.0, 0.1).unwrap();
    assert!(!h.run_until(1.0).unwrap(), "the FMU ended the run");
    assert_eq!(h.time(), 0.55);
    assert_eq!(h.real("t").unwrap(), 0.55);
}

/// canHandleVariableCommunicationStepSize="false": a step that does not divide the run gives
/// no shorter last step (which this FMU refuses with fmi2Error); the run ends at the last
/// whole step, 0.9, with a warning that names the instance and the end time.
#[test]
fn a_fixed_step_fmu_gets_no_shorter_last_step() {
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = c_fmu(d.path(), "fixed_step", FIXED_STEP_XML) else { return };
    let (code, stderr, rows) = run_one(d.path(), &fmu, "stop = 1.0\nstep = 0.3", "");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("`f` cannot take a variable communication step")
            && stderr.contains("canHandleVariableCommunicationStepSize")
            && stderr.contains("ends at t = 0.9"),
        "{stderr}"
    );
    assert_eq!(stderr.matches("cannot take a variable").count(), 1, "warned once: {stderr}");
    let last = rows.last().unwrap();
    assert!((num(&last[0]) - 0.9).abs() < 1e-12, "{rows:?}");
    assert_eq!(rows.len(), 4, "{rows:?}");
    let s = summary(d.path());
    assert_eq!(s["status"], "completed");
    assert!(s["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("t = 0.9")), "{s}");
    // A step that divides the run reaches stop, without a warning; the FMU sees one step size.
    let d = tempfile::tempdir().unwrap();
    let (code, stderr, rows) = run_one(d.path(), &fmu, "stop = 1.0\nstep = 0.1", "");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("variable communication step"), "{stderr}");
    assert!((num(&rows.last().unwrap()[0]) - 1.0).abs() < 1e-12, "{rows:?}");
}

#[test]
fn an_fmu_that_returns_fatal_stops_the_run_with_its_message_and_a_valid_csv() {
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = fatal_fmu(d.path()) else { return };
    let (code, stderr, rows) =
        run_one(d.path(), &fmu, "stop = 1.0\nstep = 0.1", "[fmu.f.parameters]\nfatal_at = 0.55");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("instance `f` at t = 0.5"), "{stderr}");
    assert!(stderr.contains("fmi2Fatal"), "{stderr}");
    assert!(stderr.contains("unrecoverable fault at t = 0.6"), "the FMU's own message: {stderr}");
    assert_eq!(rows.len(), 6, "t = 0 .. 0.5: {rows:?}");
    for (k, r) in rows.iter().enumerate() {
        assert!(r.iter().all(|c| c.parse::<f64>().is_ok()), "row {k}: {r:?}");
        let (t, x) = (num(&r[0]), num(&r[1]));
        assert!((t - 0.1 * k as f64).abs() < 1e-12 && (x - t).abs() < 1e-12, "row {k}: {r:?}");
    }
}

/// After fmi2Fatal, FMI 2.0 holds every instance of the FMU corrupt: a sweep worker must not
/// instantiate its next case in that library. The kept FMU is dropped; the next system loads
/// a fresh copy, and a system that keeps clear of the fault completes in it.
#[test]
fn a_kept_fmu_is_dropped_after_fmi2fatal() {
    use master::system::{simulate, KeptFmus, RunOptions, RunStatus};
    use std::sync::Arc;
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = fatal_fmu(d.path()) else { return };
    let spec = |fatal_at: &str| {
        common::study_spec(
            &d.path().join(format!("k{}.toml", fatal_at.len())),
            &format!(
                "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.f]\npath = \"{}\"\n[fmu.f.parameters]\nfatal_at = {fatal_at}\n",
                fmu.display()
            ),
        )
    };
    let kept = Arc::new(KeptFmus::new().unwrap());
    let opts = RunOptions { kept: Some(kept.clone()), ..Default::default() };
    let r = simulate(&spec("0.55"), &opts, None, &mut |_| {}).unwrap();
    assert!(matches!(r.status, RunStatus::Failed(_)), "{:?}", r.status);
    assert!(kept.get(&fmu).is_none(), "the library of a fatal instance is still kept");
    let r = simulate(&spec("1e300"), &opts, None, &mut |_| {}).unwrap();
    assert!(r.status.is_ok(), "{:?}", r.status);
    assert!(kept.get(&fmu).is_some_and(|f| !f.is_poisoned()), "a fresh copy is kept");
}

/// The adaptive algorithm rolls steps back through FMU states: a C FMU that does not declare
/// canGetAndSetFMUstate is refused before anything runs, with a message that names the
/// instance, the capability and the fixed-step way out (exit 2, bad input).
#[test]
fn an_fmu_without_state_is_refused_by_the_adaptive_algorithm() {
    let dir = tempfile::tempdir().unwrap();
    let Some(fmu) = c_fmu(dir.path(), "ends_early", ENDS_EARLY_XML) else { return };
    let (code, stderr, rows) =
        run_one(dir.path(), &fmu, "stop = 1.0\nstep = 0.1\nalgorithm = \"adaptive\"", "");
    assert_eq!(code, Some(2), "{stderr}");
    for word in ["`f`", "canGetAndSetFMUstate", "adaptive", "gauss-seidel"] {
        assert!(stderr.contains(word), "no {word} in: {stderr}");
    }
    assert!(rows.is_empty(), "nothing may run: {rows:?}");
}
