//! An FMU from another exporter: a minimal C FMU compiled here with gcc, which returns
//! fmi2Fatal mid-run. The master must stop, name the instance, the time and the FMU's own
//! message, and leave the rows recorded before the fault complete and valid.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fatal" guid="{fatal-c-fmu}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="fatal" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories><Category name="logStatusFatal"/></LogCategories>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fatal_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"#;

/// Compile tests/fmus/fatal.c into a `.fmu`, or `None` when gcc is absent.
fn fatal_fmu(dir: &Path) -> Option<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmus/fatal.c");
    let so = dir.join("fatal.so");
    let ok = Command::new("gcc").args(["-shared", "-fPIC", "-O1", "-o"]).arg(&so).arg(&src).status();
    if !ok.is_ok_and(|s| s.success()) {
        common::skip(&format!("gcc could not build {}", src.display()));
        return None;
    }
    let fmu = dir.join("fatal.fmu");
    let bin = std::fs::read(&so).unwrap();
    common::zip_with(&fmu, &[("modelDescription.xml", XML.as_bytes()), ("binaries/linux64/fatal.so", &bin)]);
    Some(fmu)
}

#[test]
fn an_fmu_that_returns_fatal_stops_the_run_with_its_message_and_a_valid_csv() {
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = fatal_fmu(d.path()) else { return };
    let study = d.path().join("f.toml");
    std::fs::write(
        &study,
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.f]\npath = \"{}\"\n[fmu.f.parameters]\nfatal_at = 0.55\n[output]\ndir = \"out\"\n",
            fmu.display()
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cosim")).arg("run").arg(&study).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("instance `f` at t = 0.5"), "{stderr}");
    assert!(stderr.contains("fmi2Fatal"), "{stderr}");
    assert!(stderr.contains("unrecoverable fault at t = 0.6"), "the FMU's own message: {stderr}");
    let csv = std::fs::read_to_string(d.path().join("out/results.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 6, "t = 0 .. 0.5: {csv}");
    for (k, r) in rows.iter().enumerate() {
        assert!((r[0] - 0.1 * k as f64).abs() < 1e-12 && (r[1] - r[0]).abs() < 1e-12, "row {k}: {r:?}");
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
        let study = d.path().join(format!("k{}.toml", fatal_at.len()));
        std::fs::write(
            &study,
            format!(
                "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.f]\npath = \"{}\"\n[fmu.f.parameters]\nfatal_at = {fatal_at}\n",
                fmu.display()
            ),
        )
        .unwrap();
        let s = master::study::Study::load(&study).unwrap();
        let mds = s.model_descriptions().unwrap();
        s.spec(&mds, &s.case(0).values).unwrap()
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
