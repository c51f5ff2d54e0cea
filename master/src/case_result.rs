//! One case's result: what a sweep keeps of each case it ran, in process or in a child.

use crate::statistics::Outcome;
use crate::study::Case;
use crate::system::RunReport;
use std::path::PathBuf;

/// One case's result.
#[derive(Debug)]
pub struct CaseResult {
    /// The case's index in the sweep.
    pub index: usize,
    /// The case: its name and values.
    pub case: Case,
    /// The case's trajectory and summary (`None` when the study keeps no trajectories).
    pub csv: Option<PathBuf>,
    /// The case's summary JSON (`None` when the study keeps none).
    pub summary: Option<PathBuf>,
    /// How the run went.
    pub report: RunReport,
    /// The final values and what the observer derived from the case.
    pub outcomes: Vec<(String, Outcome)>,
}

impl CaseResult {
    /// The case's name.
    pub fn name(&self) -> &str {
        &self.case.name
    }
}
