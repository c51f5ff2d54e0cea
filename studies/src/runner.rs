//! Run a study file through the master, then analyse every case with the geometry its own
//! parameters give (study values, case values, else the FMUs' defaults).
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

use crate::ensemble::EnsembleMetrics;
use crate::metrics::{Layout, Metrics, Options, Setup};
use crate::plots::{self, Figure, SweepLabels};
use crate::report::{self, RunEntry, StudyReport};
use crate::table::Table;
use crate::{Error, Result};
use master::model_description::ModelDescription;
use master::sampling::Distribution;
use master::study::{Assignment, Case, Located, Study};
use master::sweep::{run_study, StudyOptions};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One sweep plot: `metric` against the swept value `x`, a line per value of `group`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPlot {
    pub x: String,
    pub group: Option<String>,
    pub metric: String,
}

/// `[analysis.divergence]`: two runs of an ensemble's base case whose `variable` differs by
/// `delta`, written to `DIR/divergence/{base,perturbed}.csv` and plotted by
/// [`crate::ensemble_plots::divergence`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Divergence {
    pub variable: String,
    pub delta: f64,
}

/// The study's `[analysis]` table; every key is optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Analysis {
    pub title: Option<String>,
    pub layout: Layout,
    pub options: Options,
    pub sweep_plot: Vec<SweepPlot>,
    pub divergence: Option<Divergence>,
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
struct Values<'a> {
    study: &'a Study,
    mds: &'a HashMap<String, Arc<ModelDescription>>,
    case: &'a Case,
}

impl Values<'_> {
    fn get(&self, instance: &str, var: &str) -> Option<f64> {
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
pub const PERTURB_FLOOR: f64 = 1000.0;

/// Whether a perturbation `s` of the start `name` is too fine for the tolerance `rtol` and the
/// gap: the warning to give.
pub fn fine_perturbation(name: &str, s: f64, rtol: f64, gap: f64) -> Option<String> {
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
pub fn fine_perturbations(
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

/// What `run` produced.
pub struct Outcome {
    pub report: PathBuf,
    pub runs: Vec<RunEntry>,
    pub failed: usize,
}

/// The observer that computes an ensemble's metrics in memory as each case runs. The geometry
/// of every case comes from its values: a study that lacks one fails here, before any case.
fn ensemble_observer(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    analysis: &Analysis,
) -> Result<Arc<EnsembleMetrics>> {
    setup_for(study, mds, &study.case(0), &analysis.layout)?;
    for w in fine_perturbations(study, mds, &analysis.layout) {
        eprintln!("warning: {w}");
    }
    Ok(Arc::new(EnsembleMetrics {
        study: study.clone(),
        mds: mds.clone(),
        layout: analysis.layout.clone(),
        options: analysis.options.clone(),
    }))
}

/// `study_file` at each of `steps` with the same cases (`master::converge`), an ensemble's
/// metrics included; writes `convergence.csv` and `convergence.md` (the metrics' rows with their
/// definitions) into the output folder.
pub fn converge(
    study_file: &Path,
    steps: &[f64],
    opts: &StudyOptions,
    tol: master::converge::Tolerance,
) -> Result<master::converge::Converged> {
    let me = |e: master::Error| Error::Invalid(e.to_string());
    let study = Study::load(study_file).map_err(me)?;
    let analysis = Analysis::of_file(study_file)?;
    let mds = study.model_descriptions().map_err(me)?;
    let mut opts = opts.clone();
    if study.sweep.as_ref().is_some_and(|s| s.design().is_some()) {
        opts.observer = Some(ensemble_observer(&study, &mds, &analysis)?);
    }
    let c = master::converge::converge(&study, steps, &opts, tol).map_err(me)?;
    let page = c.out_dir.join("convergence.md");
    let md = crate::ensemble_report::convergence_section(&c.rows, &analysis.options);
    std::fs::write(&page, md).map_err(|e| Error::Invalid(format!("writing {}: {e}", page.display())))?;
    Ok(c)
}

/// Run `study_file` with the master, then write per-case metrics and plots and `report.md`.
/// `png` also converts each plot to PNG (needs `rsvg-convert`). An ensemble (a random sweep)
/// gets its metrics computed in memory as each case runs, and a report of their statistics.
pub fn run(study_file: &Path, opts: &StudyOptions, png: bool) -> Result<Outcome> {
    let me = |e: master::Error| Error::Invalid(e.to_string());
    let study = Study::load(study_file).map_err(me)?;
    let analysis = Analysis::of_file(study_file)?;
    let mds = study.model_descriptions().map_err(me)?;
    let is_ensemble = study.sweep.as_ref().is_some_and(|s| s.design().is_some());
    let mut opts = opts.clone();
    // Checked before the ensemble runs: a misspelt variable fails now, not after the cases.
    let divergence = match (&analysis.divergence, is_ensemble) {
        (Some(d), true) => Some(divergence_cases(&study, &mds, d)?),
        _ => None,
    };
    if is_ensemble {
        opts.observer = Some(ensemble_observer(&study, &mds, &analysis)?);
    }
    let outcome = run_study(&study, &opts).map_err(me)?;
    if let Some(cases) = &divergence {
        run_divergence(&study, &mds, cases, &opts.run, &outcome.out_dir)?;
    }
    if is_ensemble {
        let page = crate::ensemble_report::write(&outcome, &analysis, study_file, png)?;
        return Ok(Outcome { report: page, failed: outcome.failed(), runs: Vec::new() });
    }
    let plots_dir = outcome.out_dir.join("plots");
    let mut runs = Vec::new();
    for c in &outcome.cases {
        let case = &c.case;
        if c.report.rows < 2 {
            // Nothing to analyse: say why the case stopped instead of "too few rows".
            let why = match &c.report.status {
                master::system::RunStatus::Failed(e) => e.to_string(),
                s => s.label().to_string(),
            };
            return Err(Error::Invalid(format!(
                "case `{}` stopped at t = {}: {why}",
                c.name(),
                c.report.end_time
            )));
        }
        let csv = c.csv.as_ref().ok_or_else(|| {
            Error::Invalid(format!("case `{}` kept no trajectory ([output] trajectories = false)", c.name()))
        })?;
        let setup = setup_for(&study, &mds, case, &analysis.layout)?;
        let table = Table::from_path(csv)?;
        let metrics = Metrics::compute(&table, &analysis.layout, &setup, &analysis.options)?;
        // The name titles the plots and prefixes their files, which all cases share one folder for.
        let name =
            if study.sweep.is_some() { format!("{}-{}", study.name, c.name()) } else { study.name.clone() };
        let figures =
            plots::run_plots(&table, &analysis.layout, &setup, &metrics, &sanitize(&name), &plots_dir)?;
        let metrics_path = csv.with_extension("metrics.json");
        let json = serde_json::to_string_pretty(&metrics).map_err(|e| Error::Invalid(e.to_string()))?;
        std::fs::write(&metrics_path, json)
            .map_err(crate::io_err(format!("writing {}", metrics_path.display())))?;
        let case_values: BTreeMap<String, String> =
            case.values.iter().map(|a| (a.name.value.clone(), a.value.value.to_string())).collect();
        runs.push(RunEntry {
            name: c.name().to_string(),
            case_values,
            status: Some(c.report.status.label().to_string()),
            metrics,
            figures,
        });
    }
    let mut figures = Vec::new();
    for sp in &analysis.sweep_plot {
        let pts = report::sweep_points(&runs, &sp.x, sp.group.as_deref(), &sp.metric)?;
        let path = plots_dir.join(format!("sweep-{}-vs-{}.svg", sp.metric, sanitize(&sp.x)));
        let labels = SweepLabels {
            x: sp.x.clone(),
            y: sp.metric.clone(),
            group: sp.group.clone().unwrap_or_else(|| "runs".into()),
        };
        let caption = format!("{} against {}", sp.metric, sp.x);
        plots::sweep(&pts, &labels, &caption, &path)?;
        figures.push(Figure { caption, path });
    }
    let rep = StudyReport {
        title: analysis.title.clone().unwrap_or_else(|| study.name.clone()),
        description: description_of(study_file),
        runs,
        figures,
        options: analysis.options.clone(),
    };
    if png {
        plots::to_png(rep.figures.iter().chain(rep.runs.iter().flat_map(|r| r.figures.iter())))?;
    }
    let page = outcome.out_dir.join("report.md");
    report::write(&rep, &page)?;
    Ok(Outcome { report: page, failed: outcome.failed(), runs: rep.runs })
}

/// The overrides of the two divergence runs: none, and `variable` = its base value + `delta`.
fn divergence_cases(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    d: &Divergence,
) -> Result<[Vec<Assignment>; 2]> {
    let base = Case { name: "base".into(), values: Vec::new() };
    let v = Values { study, mds, case: &base };
    let bad = |why: &str| Error::Invalid(format!("[analysis.divergence] variable `{}`: {why}", d.variable));
    let (instance, var) = d.variable.split_once('.').ok_or_else(|| bad("not instance.variable"))?;
    let x = v.get(instance, var).ok_or_else(|| bad("no numeric value in the study or the FMU"))?;
    if !d.delta.is_finite() || d.delta == 0.0 {
        return Err(bad("delta must be a finite non-zero number"));
    }
    let perturbed = vec![Assignment {
        name: Located { value: d.variable.clone(), line: 0, column: 0 },
        value: Located { value: toml::Value::Float(x + d.delta), line: 0, column: 0 },
    }];
    // Resolving the spec checks the name and the value against the FMU.
    study.spec(mds, &perturbed).map_err(|e| bad(&e.to_string()))?;
    Ok([Vec::new(), perturbed])
}

/// Runs the two divergence cases into [`crate::ensemble_plots::divergence_files`]; a run that
/// fails keeps what it recorded (the plot shows it), with a warning.
fn run_divergence(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    cases: &[Vec<Assignment>; 2],
    run: &master::system::RunOptions,
    out_dir: &Path,
) -> Result<()> {
    let me = |e: master::Error| Error::Invalid(e.to_string());
    let (a, b) = crate::ensemble_plots::divergence_files(out_dir);
    if let Some(d) = a.parent() {
        std::fs::create_dir_all(d).map_err(crate::io_err(format!("creating {}", d.display())))?;
    }
    for (values, csv) in cases.iter().zip([a, b]) {
        let spec = study.spec(mds, values).map_err(me)?;
        let report = master::system::simulate(&spec, run, Some(&csv), &mut |_| {}).map_err(me)?;
        if !report.status.is_ok() {
            eprintln!(
                "warning: divergence run {}: {} at t = {}",
                csv.display(),
                report.status.label(),
                report.end_time
            );
        }
    }
    Ok(())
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
