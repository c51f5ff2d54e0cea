//! The JSON summary written beside each run's CSV.

use crate::error::{Error, Result};
use crate::system::{RunReport, RunStatus, SystemSpec};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One instance in a [`Summary`].
#[derive(Debug, Serialize)]
pub struct InstanceSummary {
    /// Its name in the study.
    pub name: String,
    /// Its `.fmu` file.
    pub fmu: String,
    /// The `modelName`.
    pub model: String,
    /// The `guid` (FMI 3.0: `instantiationToken`).
    pub guid: String,
}

/// `summary.json`: what one run did, for scripts and the sweep table.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// The study's name.
    pub study: String,
    /// The case's name (the study's for a single run).
    pub case: String,
    /// "completed", "terminated" (a clean early end requested by an FMU) or "failed".
    pub status: String,
    /// The error of a failed run.
    pub error: Option<String>,
    /// The instance that ended a terminated run.
    pub terminated_by: Option<String>,
    /// The master algorithm.
    pub algorithm: crate::system::Algorithm,
    /// Start time.
    pub start: f64,
    /// Stop time.
    pub stop: f64,
    /// Communication step.
    pub step: f64,
    /// Time of the last completed communication point.
    pub end_time: f64,
    /// Communication steps done.
    pub steps: u64,
    /// Rows written to the CSV.
    pub rows: u64,
    /// Wall time of the run, in seconds.
    pub wall_time_s: f64,
    /// Wall time per communication step, all instances together.
    pub us_per_step: f64,
    /// The CSV file, if the run wrote one.
    pub csv: Option<String>,
    /// The values this case set on top of the study (a sweep case's values).
    pub case_values: BTreeMap<String, String>,
    /// Last recorded values (null for NaN).
    pub final_values: BTreeMap<String, f64>,
    /// The instances, in study order.
    pub instances: Vec<InstanceSummary>,
    /// Warnings of the run.
    pub warnings: Vec<String>,
    /// The adaptive algorithm's statistics: accepted and rejected macro steps, doStep calls,
    /// the smallest and largest step, the largest error estimate, the time in rollbacks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coupling: Option<crate::system::Statistics>,
}

impl Summary {
    /// The summary of `report`, a run of `case` of `study`.
    pub fn new(
        study: &str,
        case: &str,
        case_values: &[(String, String)],
        spec: &SystemSpec,
        report: &RunReport,
        csv: Option<&Path>,
    ) -> Summary {
        let (error, terminated_by) = match &report.status {
            RunStatus::Failed(e) => (Some(e.to_string()), None),
            RunStatus::Terminated { instance } => (None, Some(instance.clone())),
            s @ RunStatus::Crashed { .. } => (s.crash_text(), None),
            RunStatus::Completed | RunStatus::Interrupted => (None, None),
        };
        let wall = report.wall_time.as_secs_f64();
        Summary {
            study: study.to_string(),
            case: case.to_string(),
            status: report.status.label().to_string(),
            error,
            terminated_by,
            algorithm: spec.algorithm,
            start: spec.start,
            stop: spec.stop,
            step: spec.step,
            end_time: report.end_time,
            steps: report.steps,
            rows: report.rows,
            wall_time_s: wall,
            us_per_step: if report.steps > 0 { wall * 1e6 / report.steps as f64 } else { 0.0 },
            csv: csv.and_then(|p| p.file_name()).map(|f| f.to_string_lossy().into_owned()),
            case_values: case_values.iter().cloned().collect(),
            final_values: report.final_values.iter().cloned().collect(),
            instances: spec
                .instances
                .iter()
                .map(|i| InstanceSummary {
                    name: i.name.clone(),
                    fmu: i.path.display().to_string(),
                    model: i.md.model_name.clone(),
                    guid: i.md.guid.clone(),
                })
                .collect(),
            warnings: spec.warnings.clone(),
            coupling: report.coupling.clone(),
        }
    }

    /// Writes it as pretty JSON to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::io("formatting the summary", std::io::Error::other(e)))?;
        std::fs::write(path, text + "\n").map_err(|e| Error::io(format!("writing {}", path.display()), e))
    }
}
