//! `pinstudy report DIR` on a folder `pinstudy run` wrote (issue 30): each case is analysed as
//! its study set it up, so the no-pins case has no pins (no "pins in at"), and the plots keep
//! the names the run gave them, with no second set beside them. Needs `cargo xtask pack`
//! (target/fmu, or the folder FMU_DIR names).

use std::path::Path;
use std::process::Command;

fn pinstudy(args: &[&dyn AsRef<std::ffi::OsStr>]) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pinstudy"));
    for a in args {
        c.arg(a);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The row of `case` in the report's first table, as cells.
fn row(report: &str, case: &str) -> Vec<String> {
    let line = report
        .lines()
        .find(|l| l.starts_with(&format!("| {case} |")))
        .unwrap_or_else(|| panic!("no row {case}"));
    line.split('|').map(|c| c.trim().to_string()).collect()
}

#[test]
fn the_report_of_a_run_folder_is_the_runs_report() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let fmus = std::env::var_os("FMU_DIR").map_or_else(|| root.join("target/fmu"), std::path::PathBuf::from);
    assert!(fmus.join("rotor.fmu").exists(), "run `cargo xtask pack` first");
    let text = std::fs::read_to_string(root.join("studies/flagship.toml")).unwrap();
    assert!(text.contains("stop = 20.0\n"), "flagship.toml changed shape");
    // 6 s: the pins are in at 2.8 s in the active case.
    let text = text
        .replace("stop = 20.0\n", "stop = 6.0\n")
        .replace("\"../target/fmu/", &format!("\"{}/", fmus.display()));
    let d = tempfile::tempdir().unwrap();
    let study = d.path().join("flagship.toml");
    std::fs::write(&study, text).unwrap();
    let out = d.path().join("out");
    pinstudy(&[&"run", &"--jobs", &"2", &"--out", &out, &study]);
    let by_run = std::fs::read_to_string(out.join("report.md")).unwrap();
    let plots = listing(&out.join("plots"));
    pinstudy(&[&"report", &out]);
    let by_report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(listing(&out.join("plots")), plots, "the report renamed or added plots");
    for case in ["active-pins", "no-pins"] {
        assert_eq!(row(&by_report, case), row(&by_run, case), "{case}");
    }
    // The no-pins case has no pins to be in.
    let header = row(&by_run, "case");
    let pins_in = header.iter().position(|c| c == "pins in at [s]").expect("a pins-in column");
    assert_eq!(row(&by_report, "no-pins")[pins_in], "–");
    assert_ne!(row(&by_report, "active-pins")[pins_in], "–");
}
