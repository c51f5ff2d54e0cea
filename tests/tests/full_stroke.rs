//! Issue 19, item 3: our own FMUs agree on the gap. The pins in length control driven to the full
//! stroke (default stroke = gap = 5 mm, 800 steps of 6.25 um: 0.005000000000000001 m) feed the
//! rotor, whose r0 = R_b - R_d is 0.0049999999999999975 m; the rotor must take that as r0 (it used
//! to fail its step at t = 0.799 s and stay in Error). Closed loop through the master, every pin
//! at full stroke, 1000 pulses/s; the rotor at rest, so the pins reach the disc's rim exactly and
//! the disc stays where it is. Needs `cargo xtask pack` first.

use master::study::Study;
use master::sweep::{run_study, StudyOptions};
use studies::table::Table;
use system_tests::{col, root};

fn study_text() -> String {
    let fmu = |n: &str| root().join("target").join("fmu").join(format!("{n}.fmu")).display().to_string();
    let mut s = format!(
        r#"
[experiment]
stop = 1.2
step = 1e-3
algorithm = "gauss-seidel"
order = ["pins", "rotor"]

[fmu.rotor]
path = "{}"

[fmu.pins]
path = "{}"
[fmu.pins.parameters]
mode = 1
pulse_rate = 1000.0

[connections]
"#,
        fmu("rotor"),
        fmu("pins")
    );
    for i in 1..=4 {
        s += &format!("\"pins.pin[{i}].protrusion\" = \"rotor.pin[{i}].protrusion\"\n");
        s += &format!("\"rotor.pin[{i}].force_peak\" = \"pins.pin[{i}].force\"\n");
    }
    s += "\n[record]\nvariables = [\"rotor.r\", \"rotor.impacts.pins\"";
    for i in 1..=4 {
        s += &format!(
            ", \"pins.pin[{i}].protrusion\", \"pins.pin[{i}].steps\", \"rotor.pin[{i}].protrusion\""
        );
    }
    s += "]\n";
    s
}

#[test]
fn every_pin_at_full_stroke_runs_through_the_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full-stroke.toml");
    let mut text = study_text();
    // The length-control targets: the full stroke.
    let targets: String = (1..=4).map(|i| format!("\"pin[{i}].target\" = 0.005\n")).collect();
    text = text.replace("pulse_rate = 1000.0\n", &format!("pulse_rate = 1000.0\n{targets}"));
    std::fs::write(&path, text).unwrap();
    let study = Study::load(&path).unwrap_or_else(|e| panic!("{e}"));
    for f in &study.fmus {
        assert!(f.path.exists(), "{} is missing: run `cargo xtask pack` first", f.path.display());
    }
    let opts = StudyOptions { jobs: 1, out: Some(dir.path().join("out")), ..Default::default() };
    let outcome = run_study(&study, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        outcome.failed(),
        0,
        "{:?}",
        outcome.cases.iter().map(|c| c.report.status.label()).collect::<Vec<_>>()
    );
    let t = Table::from_path(outcome.cases[0].csv.as_ref().expect("a trajectory")).unwrap();
    let r0 = 0.055 - 0.050;
    for i in 1..=4 {
        let (steps, fed) =
            (col(&t, &format!("pins.pin[{i}].steps")), col(&t, &format!("rotor.pin[{i}].protrusion")));
        // 800 steps from t = 0.001 s at 1000 pulses/s: full stroke from t = 0.8 s to the end.
        assert_eq!(*steps.last().unwrap(), 800.0, "pin {i}");
        let full = *fed.last().unwrap();
        assert!(full > r0 && full - r0 < 1e-17, "pin {i}: the rotor was fed {full}, r0 = {r0}");
        let at_full = t.time().iter().zip(steps).filter(|(_, &s)| s == 800.0).count();
        assert!(at_full >= 400, "pin {i}: {at_full} samples at full stroke");
    }
    // The pins touch the rim of the disc at rest, no deeper: no force, no motion.
    assert!(col(&t, "rotor.r").iter().all(|&r| r == 0.0));
    assert_eq!(*col(&t, "rotor.impacts.pins").last().unwrap(), 0.0);
}
