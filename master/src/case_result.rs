//! One case's result: what a sweep keeps of each case it ran, in process or in a child.

use crate::statistics::Outcome;
use crate::study::Case;
use crate::system::RunReport;
use std::path::PathBuf;

/// One case's result.
#[derive(Debug)]
pub struct CaseResult {
    pub index: usize,
    pub case: Case,
    /// The case's trajectory and summary (`None` when the study keeps no trajectories).
    pub csv: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub report: RunReport,
    /// The final values and what the observer derived from the case.
    pub outcomes: Vec<(String, Outcome)>,
}

impl CaseResult {
    pub fn name(&self) -> &str {
        &self.case.name
    }
}
