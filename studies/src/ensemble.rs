//! Ensembles of rotor runs: each case's metrics computed in memory as it runs (at every
//! communication point, whatever the CSV's decimation), handed to the master as the case's
//! outcomes, so that `sweep.csv` and `statistics.csv` carry them beside the final values.

use crate::metrics::{Layout, Metrics, Options, Setup};
use crate::table::Table;
use master::statistics::Outcome;
use master::study::{Case, Study};
use master::sweep::{CaseObserver, Observers};
use master::system::{RowObserver, RunReport};
use std::collections::HashMap;
use std::sync::Arc;

/// The outcomes of an ensemble's cases, in the order `sweep.csv` lists them (an outcome a case
/// cannot measure, such as whirl at standstill, is left empty): [`Metrics::events`] then
/// [`Metrics::values`], each defined in [`crate::metrics::DEFINITIONS`]. Events become
/// probabilities in `statistics.csv`, numbers their distribution.
pub(crate) const OUTCOMES: [&str; 21] = [
    "metric:passed_resonance",
    "metric:reached_resonance",
    "metric:captured",
    "metric:wall_contact",
    "metric:wall_contact_before_pins_in",
    "metric:wall_contact_after_pins_in",
    "metric:wall_contact_while_pins_in",
    "metric:full_rub",
    "metric:backward_whirl",
    "metric:wall_contact_time",
    "metric:wall_contact_time_after_pins_in",
    "metric:wall_contact_time_while_pins_in",
    "metric:max_radius_ratio",
    "metric:pin_impacts",
    "metric:pin_force_max",
    "metric:pin_pressure_max",
    "metric:pin_yield_ratio",
    "metric:lost_steps",
    "metric:pins_inserted_at",
    "metric:final_speed_ratio",
    "metric:final_speed",
];

/// A case's metrics as named outcomes (a subset of [`OUTCOMES`]: those it can measure).
pub(crate) fn outcomes(m: &Metrics) -> Vec<(String, Outcome)> {
    let events = m.events().into_iter().filter_map(|(n, b)| Some((n, Outcome::Event(b?))));
    let values = m.values().into_iter().filter_map(|(n, v)| Some((n, Outcome::Value(v?))));
    let out: Vec<(String, Outcome)> = events.chain(values).map(|(n, o)| (format!("metric:{n}"), o)).collect();
    debug_assert!(out.iter().all(|(n, _)| OUTCOMES.contains(&n.as_str())));
    out
}

/// Keeps a case's rows in memory (one case per worker at a time, so memory does not grow
/// with the ensemble) and computes its metrics when it ends.
pub(crate) struct MetricsObserver {
    pub(crate) layout: Layout,
    pub(crate) setup: Setup,
    pub(crate) options: Options,
    names: Vec<String>,
    /// The rows one after the other (time first), turned into columns when the case ends: one
    /// copy of a row per step instead of a push per column.
    rows: Vec<f64>,
}

impl MetricsObserver {
    pub(crate) fn new(layout: Layout, setup: Setup, options: Options) -> MetricsObserver {
        MetricsObserver { layout, setup, options, names: Vec::new(), rows: Vec::new() }
    }

    /// The rows kept, as one column per name.
    fn columns_of(&self) -> Vec<Vec<f64>> {
        let width = self.names.len();
        (0..width).map(|c| self.rows.iter().skip(c).step_by(width).copied().collect()).collect()
    }
}

impl RowObserver for MetricsObserver {
    fn columns(&mut self, columns: &[String]) {
        self.names = std::iter::once("time".to_string()).chain(columns.iter().cloned()).collect();
        self.rows.clear();
    }

    fn expect_rows(&mut self, rows: usize) {
        // Reserved once instead of reallocated and copied as it doubles. Up to 2^20 rows'
        // worth: a very long run still grows as it goes.
        self.rows.reserve_exact(rows.min(1 << 20) * self.names.len());
    }

    fn row(&mut self, time: f64, values: &[f64]) {
        debug_assert_eq!(values.len() + 1, self.names.len());
        self.rows.push(time);
        self.rows.extend_from_slice(values);
    }
}

impl CaseObserver for MetricsObserver {
    fn finish(self: Box<Self>, report: &RunReport) -> Vec<(String, Outcome)> {
        if !report.status.is_ok() {
            return Vec::new();
        }
        let me = *self;
        let cols = me.columns_of();
        let metrics = Table::from_columns(me.names, cols)
            .and_then(|t| Metrics::compute(&t, &me.layout, &me.setup, &me.options));
        match metrics {
            Ok(m) => outcomes(&m),
            // A case too short to measure has no metrics; its final values still count.
            Err(_) => Vec::new(),
        }
    }
}

/// The observers of an ensemble's cases: each case's geometry from its own values.
pub(crate) struct EnsembleMetrics {
    pub(crate) study: Study,
    pub(crate) mds: HashMap<String, Arc<master::model_description::ModelDescription>>,
    pub(crate) layout: Layout,
    pub(crate) options: Options,
}

impl Observers for EnsembleMetrics {
    fn outcome_names(&self) -> Vec<String> {
        OUTCOMES.iter().map(|s| s.to_string()).collect()
    }

    fn observer(&self, _index: usize, case: &Case) -> Box<dyn CaseObserver> {
        // Checked on case 0 before the run; a case whose values break it gets the defaults.
        let setup = crate::analysis::setup_for(&self.study, &self.mds, case, &self.layout)
            .unwrap_or_else(|_| Setup::appendix_a());
        Box::new(MetricsObserver::new(self.layout.clone(), setup, self.options.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::OUTCOMES;
    use crate::metrics::tests::spiral_then_backward_roll;
    use crate::metrics::{definition, Layout, Metrics, Options, Setup};

    /// The list `sweep.csv` is laid out by is the metrics' own, and every entry has a definition.
    #[test]
    fn outcomes_are_the_metrics_events_and_values_and_all_are_defined() {
        let setup = Setup::appendix_a().without_pins();
        let (tab, _) = spiral_then_backward_roll(&setup);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        let names: Vec<String> = m
            .events()
            .iter()
            .map(|e| e.0)
            .chain(m.values().iter().map(|v| v.0))
            .map(|n| format!("metric:{n}"))
            .collect();
        assert_eq!(names, OUTCOMES);
        for o in OUTCOMES {
            assert!(definition(&o["metric:".len()..], &Options::default()).is_some(), "{o}");
        }
    }
}
