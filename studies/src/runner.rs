//! Run a study file through the master, then analyse every case with the geometry its own
//! parameters give (study values, case values, else the FMUs' defaults; see [`crate::analysis`]).

use crate::analysis::{description_of, fine_perturbations, sanitize, setup_for, Values};
pub use crate::analysis::{Analysis, Divergence};
use crate::ensemble::EnsembleMetrics;
use crate::metrics::Metrics;
use crate::plots::{self, Figure, SweepLabels};
use crate::report::{self, RunEntry, StudyReport};
use crate::table::Table;
use crate::{Error, Result};
use master::model_description::ModelDescription;
use master::study::{Assignment, Case, Located, Study};
use master::sweep::{run_study, Observers, StudyOptions};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What `run` produced.
pub struct Outcome {
    /// The Markdown page written: `report.md` in the study's output folder.
    pub report: PathBuf,
    /// The runs analysed, one per case (empty for an ensemble, whose report is statistics).
    pub runs: Vec<RunEntry>,
    /// The number of cases that failed or crashed.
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
    Ok(ensemble_metrics(study, mds, analysis))
}

fn ensemble_metrics(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    analysis: &Analysis,
) -> Arc<EnsembleMetrics> {
    Arc::new(EnsembleMetrics {
        study: study.clone(),
        mds: mds.clone(),
        layout: analysis.layout.clone(),
        options: analysis.options.clone(),
    })
}

/// The observers of one case in the child process of `--isolate` (`pinstudy run-case`), which
/// must be those of [`run`]: an ensemble's metrics (the `[analysis]` table of `study_copy`, the
/// output folder's copy of the study), nothing for other studies, whose cases are analysed
/// from their CSVs after the run. The checks and warnings were the parent's.
pub fn case_observers(
    study: &Study,
    mds: &HashMap<String, Arc<ModelDescription>>,
    study_copy: &Path,
) -> Result<Option<Arc<dyn Observers>>> {
    if study.sweep.as_ref().is_none_or(|s| s.design().is_none()) {
        return Ok(None);
    }
    let analysis = Analysis::of_file(study_copy)?;
    Ok(Some(ensemble_metrics(study, mds, &analysis)))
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
    let study = master::load::user_study(study_file)?;
    let analysis = Analysis::of_file(study_file)?;
    let mds = study.model_descriptions()?;
    let mut opts = opts.clone();
    if study.sweep.as_ref().is_some_and(|s| s.design().is_some()) {
        opts.observer = Some(ensemble_observer(&study, &mds, &analysis)?);
    }
    let c = master::converge::converge(&study, steps, &opts, tol)?;
    let page = c.out_dir.join("convergence.md");
    let md = crate::ensemble_report::convergence_section(&c.rows, &analysis.options);
    std::fs::write(&page, md).map_err(|e| Error::Invalid(format!("writing {}: {e}", page.display())))?;
    Ok(c)
}

/// Run `study_file` with the master, then write per-case metrics and plots and `report.md`.
/// `png` also converts each plot to PNG (needs `rsvg-convert`). An ensemble (a random sweep)
/// gets its metrics computed in memory as each case runs, and a report of their statistics.
pub fn run(study_file: &Path, opts: &StudyOptions, png: bool) -> Result<Outcome> {
    let study = master::load::user_study(study_file)?;
    let analysis = Analysis::of_file(study_file)?;
    let mds = study.model_descriptions()?;
    let is_ensemble = study.sweep.as_ref().is_some_and(|s| s.design().is_some());
    let mut opts = opts.clone();
    // Checked before the ensemble runs: a misspelt point or variable fails now, not after the
    // cases.
    if let Some(b) = &analysis.baseline {
        crate::analysis::check_baseline(study_file, b, &crate::compare::point_names(&study))?;
    }
    let divergence = match (&analysis.divergence, is_ensemble) {
        (Some(d), true) => Some(divergence_cases(&study, &mds, d)?),
        _ => None,
    };
    if is_ensemble {
        opts.observer = Some(ensemble_observer(&study, &mds, &analysis)?);
    }
    let outcome = run_study(&study, &opts)?;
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
            return Err(Error::Failed(format!(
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
        let figures = plots::run_plots(
            &table,
            &analysis.layout,
            &setup,
            &metrics,
            &crate::analysis::plot_name(&study, c.name()),
            &plots_dir,
        )?;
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
        description: crate::introduction::introduction(&study, &description_of(study_file)),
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
    let (a, b) = crate::ensemble_plots::divergence_files(out_dir);
    if let Some(d) = a.parent() {
        std::fs::create_dir_all(d).map_err(crate::io_err(format!("creating {}", d.display())))?;
    }
    for (values, csv) in cases.iter().zip([a, b]) {
        let spec = study.spec(mds, values)?;
        let report = master::system::simulate(&spec, run, Some(&csv), &mut |_| {})?;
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
