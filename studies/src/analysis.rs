//! What a study file asks of pinstudy (its `[analysis]` table), and the geometry of each case
//! from its own parameters (study values, case values, else the FMUs' defaults).
//!
//! A study may carry an `[analysis]` table, which the master leaves to post-processors:
//!
//! ```toml
//! [analysis]
//! title = "Are the pins fast enough?"
//! [[analysis.sweep_plot]]
//! x = "pins.pulse_rate"          # a swept value
//! group = "rotor.pin.count"      # optional: one line per value
//! metric = "wall_contact_time"   # a field of Metrics
//! [analysis.divergence]          # ensembles: after the cases, run the base case twice, the
//! variable = "rotor.x0"          # second with this value increased by delta, and plot the
//! delta = 1e-12                  # distance between the two disc centres against time
//! ```
//!
//! and, for an ensemble, `baseline = "POINT"` (a key of `[analysis]`, before its sub-tables):
//! the report then compares every other point with that one, as `pinstudy compare DIR
//! --baseline POINT` does.

use crate::metrics::{Layout, Options, Setup};
use crate::{Error, Result};
use master::model_description::ModelDescription;
use master::sampling::Distribution;
use master::study::{Case, Study};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// One sweep plot: `metric` against the swept value `x`, a line per value of `group`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SweepPlot {
    pub(crate) x: String,
    pub(crate) group: Option<String>,
    pub(crate) metric: String,
}

/// `[analysis.divergence]`: two runs of an ensemble's base case whose `variable` differs by
/// `delta`, written to `DIR/divergence/{base,perturbed}.csv` and plotted by
/// [`crate::ensemble_plots::divergence`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Divergence {
    /// The variable perturbed in the second run, as `instance.variable` (`rotor.x0`).
    pub variable: String,
    /// What the second run adds to the variable's value in the base case, in the variable's
    /// unit; finite and non-zero.
    pub delta: f64,
}

/// The study's `[analysis]` table; every key is optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Analysis {
    /// The report's title; the study's name if not given.
    pub title: Option<String>,
    pub(crate) layout: Layout,
    pub(crate) options: Options,
    pub(crate) sweep_plot: Vec<SweepPlot>,
    pub(crate) divergence: Option<Divergence>,
    /// The point of an ensemble that the report compares every other point with.
    pub(crate) baseline: Option<String>,
}

impl Analysis {
    /// The `[analysis]` table of a study file, or the defaults.
    pub fn of_file(path: &Path) -> Result<Analysis> {
        let text =
            std::fs::read_to_string(path).map_err(crate::io_err(format!("reading {}", path.display())))?;
        let doc: toml::Table =
            toml::from_str(&text).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        match doc.get("analysis") {
            None => Ok(Analysis::default()),
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e| Error::Invalid(format!("{}: [analysis]: {e}", path.display()))),
        }
    }
}

/// Where `[analysis] baseline` is written in the study file `path`: 1-based line and column
/// (1, 1 if it cannot be found, which a file that parsed as a study always allows).
fn baseline_position(path: &Path) -> (usize, usize) {
    #[derive(Deserialize)]
    struct Doc {
        analysis: Option<Table>,
    }
    #[derive(Deserialize)]
    struct Table {
        baseline: Option<toml::Spanned<String>>,
    }
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let Some(start) = toml::from_str::<Doc>(&text)
        .ok()
        .and_then(|d| d.analysis?.baseline)
        .map(|b| b.span().start)
        .filter(|s| *s <= text.len())
    else {
        return (1, 1);
    };
    let before = &text[..start];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (before.matches('\n').count() + 1, before[line_start..].chars().count() + 1)
}

/// Refuses `[analysis] baseline` of the study file `path` unless it is one of `points` (the
/// ensemble's, [`crate::compare::point_names`]) and another point is there to compare with it;
/// the error names the file and line.
pub(crate) fn check_baseline(path: &Path, baseline: &str, points: &[String]) -> Result<()> {
    let message = if points.is_empty() {
        Some("[analysis] baseline needs an ensemble (a random [sweep]) to compare its points".to_string())
    } else if !points.iter().any(|p| p == baseline) {
        let list: Vec<String> = points.iter().map(|p| format!("`{p}`")).collect();
        Some(format!("[analysis] baseline: no point `{baseline}` (the study's points: {})", list.join(", ")))
    } else if points.len() < 2 {
        Some(format!("[analysis] baseline: no point besides `{baseline}` to compare with it"))
    } else {
        None
    };
    match message {
        None => Ok(()),
        Some(message) => {
            let (line, column) = baseline_position(path);
            Err(Error::Input { file: path.display().to_string(), line, column, message })
        }
    }
}

/// The leading `#` comment block of a study file: what the study asks, for its report.
pub fn description_of(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .map(|l| l.trim_start_matches('#').trim())
        .collect::<Vec<_>>()
        .join(" ")
}

/// A parameter's value in one case: the case's assignment, else the study's, else the default.
pub(crate) struct Values<'a> {
    pub(crate) study: &'a Study,
    pub(crate) mds: &'a HashMap<String, Arc<ModelDescription>>,
    pub(crate) case: &'a Case,
}

impl Values<'_> {
    pub(crate) fn get(&self, instance: &str, var: &str) -> Option<f64> {
        let full = format!("{instance}.{var}");
        if let Some(a) = self.case.values.iter().find(|a| a.name.value == full) {
            return number(&a.value.value);
        }
        let fmu = self.study.fmus.iter().find(|f| f.name.value == instance)?;
        if let Some(a) = fmu.parameters.iter().find(|a| a.name.value == var) {
            return number(&a.value.value);
        }
        self.mds.get(instance)?.variable(var)?.start.as_ref()?.as_f64()
    }

    fn has(&self, instance: &str) -> bool {
        self.study.fmus.iter().any(|f| f.name.value == instance)
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Boolean(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    }
}

/// Smallest `perturb` of the disc's start for an ensemble, in units of rtol x gap (the size of the
/// integrator's local error in position). Closer starts stay within the integrator's own error
/// until the first impacts, so every run has the same first impacts, and those are the
/// integrator's and its tolerance's: the statistics then move with the numerics. Measured on the
/// flagship's elastic-pins point, 3,000 to 10,000 runs at rtol 1e-8 and 1e-9 (BENCHMARKS.md 5c):
/// 2e-4 x rtol x gap (1e-12 m) moved P(backward whirl) by 4 sigma, 20 x left one pin's lost steps
/// 3 sigma apart, 2,000 x and 20,000 x agreed on every statistic.
pub(crate) const PERTURB_FLOOR: f64 = 1000.0;

/// Whether a perturbation `s` of the start `name` is too fine for the tolerance `rtol` and the
/// gap: the warning to give.
pub(crate) fn fine_perturbation(name: &str, s: f64, rtol: f64, gap: f64) -> Option<String> {
    let floor = PERTURB_FLOOR * rtol * gap;
    (s > 0.0 && s < floor).then(|| {
        format!(
            "`{name}` is perturbed by {s:e} m, below {PERTURB_FLOOR} x rtol x gap = {floor:.1e} m: the runs \
             share the integrator's trajectory through the first impacts, and the statistics depend on \
             the numerics (perturb by at least {floor:.1e} m)"
        )
    })
}

/// [`fine_perturbation`] for each perturbed start of the disc (x0, y0) in the study's ensemble,
/// at the base case's tolerance and gap.
pub(crate) fn fine_perturbations(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    layout: &Layout,
) -> Vec<String> {
    let case = study.case(0);
    let v = Values { study, mds, case: &case };
    let rotor = layout.rotor.as_str();
    let (Some(rtol), Some(rb), Some(rd)) = (v.get(rotor, "rtol"), v.get(rotor, "R_b"), v.get(rotor, "R_d"))
    else {
        return Vec::new();
    };
    let Some(sweep) = &study.sweep else { return Vec::new() };
    sweep
        .random()
        .iter()
        .filter(|r| [format!("{rotor}.x0"), format!("{rotor}.y0")].contains(&r.name.value))
        .filter_map(|r| match r.dist {
            Distribution::Perturb { s } => fine_perturbation(&r.name.value, s, rtol, rb - rd),
            _ => None,
        })
        .collect()
}

/// The rotor geometry, resonances and pin target of one case.
pub fn setup_for(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    case: &Case,
    layout: &Layout,
) -> Result<Setup> {
    let v = Values { study, mds, case };
    let rotor = layout.rotor.as_str();
    let need = |var: &str| {
        v.get(rotor, var).ok_or_else(|| Error::Invalid(format!("study has no value for {rotor}.{var}")))
    };
    let n = need("pin.count")? as usize;
    let pin_angles = (1..=n).map(|i| need(&format!("pin[{i}].angle"))).collect::<Result<Vec<_>>>()?;
    // Moving pins go to the actuators' insertion length; fixed pins stand at the rotor's input.
    let protrusion = if v.has(&layout.pins) {
        v.get(&layout.pins, "insert_length")
    } else {
        v.get(rotor, "pin[1].protrusion")
    };
    let ctl = layout.controller.as_str();
    let resonances_hz: Vec<f64> =
        (1..=4).filter_map(|k| v.get(ctl, &format!("f_res[{k}]"))).filter(|f| *f > 0.0).collect();
    let setup = Setup {
        r_disc: need("R_d")?,
        r_bearing: need("R_b")?,
        pin_angles,
        protrusion: protrusion.filter(|p| *p > 0.0),
        omega_n: (need("k1")? / need("m")?).sqrt(),
        band: v.get(ctl, "band").unwrap_or(0.2),
        resonances_hz,
    };
    Ok(if n == 0 { setup.without_pins() } else { setup })
}

/// A name made safe for a file name.
/// The name a case's plots are filed under in the study's folder: the study's, with the case's
/// for a sweep (all cases share one folder).
pub fn plot_name(study: &Study, case: &str) -> String {
    sanitize(&if study.sweep.is_some() { format!("{}-{case}", study.name) } else { study.name.clone() })
}

pub(crate) fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '_' }).collect()
}

#[cfg(test)]
mod tests {
    use super::fine_perturbation;

    /// At rtol 1e-8 and a 5 mm gap the floor is 5e-8 m: the flagship's former 1e-12 m and the
    /// 1e-9 m that still left a statistic 3 sigma apart are flagged, 1e-7 m and 1e-6 m are not;
    /// the floor follows the tolerance; no perturbation is no warning.
    #[test]
    fn perturbations_below_the_integrators_error_are_flagged() {
        let w = fine_perturbation("rotor.x0", 1e-12, 1e-8, 5e-3).expect("too fine");
        assert!(w.contains("rotor.x0") && w.contains("5.0e-8"), "{w}");
        assert!(fine_perturbation("rotor.x0", 1e-9, 1e-8, 5e-3).is_some());
        assert!(fine_perturbation("rotor.x0", 1e-7, 1e-8, 5e-3).is_none());
        assert!(fine_perturbation("rotor.x0", 1e-6, 1e-8, 5e-3).is_none());
        assert!(fine_perturbation("rotor.x0", 1e-9, 1e-10, 5e-3).is_none());
        assert!(fine_perturbation("rotor.x0", 0.0, 1e-8, 5e-3).is_none());
    }
}
