//! Tests across crates (tests/tests) and the interoperability suite (tests/python). The helpers
//! here run a study file from `studies/` through the master into a temporary folder.
#![forbid(unsafe_code)]

use master::study::Study;
use master::sweep::{run_study, StudyOptions};
use std::path::PathBuf;
use studies::table::Table;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ lives in the workspace").to_path_buf()
}

/// Run `studies/<file>` (its FMUs packed by `cargo xtask pack`); one table per case, in order.
pub fn run_study_file(file: &str) -> Vec<(String, Table)> {
    let study = Study::load(&root().join("studies").join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    for f in &study.fmus {
        assert!(f.path.exists(), "{} is missing: run `cargo xtask pack` first", f.path.display());
    }
    let out = tempfile::tempdir().expect("a temporary folder");
    let opts = StudyOptions { jobs: 2, out: Some(out.path().to_path_buf()), ..Default::default() };
    let outcome = run_study(&study, &opts).unwrap_or_else(|e| panic!("{file}: {e}"));
    let statuses: Vec<_> = outcome.cases.iter().map(|c| c.report.status.label()).collect();
    assert_eq!(outcome.failed(), 0, "{file}: a case failed: {statuses:?}");
    outcome
        .cases
        .iter()
        .map(|c| {
            (
                c.name().to_string(),
                Table::from_path(c.csv.as_ref().expect("a trajectory")).expect("the case's CSV"),
            )
        })
        .collect()
}

/// A recorded column, or a panic naming it.
pub fn col<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    t.require(name).unwrap_or_else(|e| panic!("{e}"))
}
