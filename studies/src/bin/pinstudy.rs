//! `pinstudy`: rotor post-processing of master output folders.
//!
//! `pinstudy analyze run.csv` prints a run's metrics as JSON and writes its plots;
//! `pinstudy report OUT_DIR` gathers a study folder (results.csv or cases/*.csv) into
//! `OUT_DIR/report.md` with plots in `OUT_DIR/plots/`, plus a sweep plot on request;
//! `pinstudy compare A B` sets two ensembles' statistics side by side.
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use master::cli_args::OutputArgs;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use studies::compare::{self, Comparison, Ensemble};
use studies::plots::{self, Figure, SweepLabels};
use studies::report::{self, StudyReport};
use studies::{Layout, Metrics, Options, Setup, Table};

/// Geometry, instance names and metric thresholds; every table and key is optional
/// (defaults: Appendix A with 4 pins at 1.1 L_min, instances rotor/pins/controller).
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Config {
    setup: Setup,
    layout: Layout,
    options: Options,
}

#[derive(Parser)]
#[command(
    name = "pinstudy",
    about = "Metrics, plots and reports of rotor runs recorded by the co-simulation master"
)]
struct Cli {
    /// TOML file with `[setup]`, `[layout]`, `[options]` (see `studies::metrics`).
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    /// Use the rig-like geometry (docs/model.md, rig-like parameters) instead of Appendix A.
    #[arg(long, global = true)]
    rig: bool,
    /// The run has no pins.
    #[arg(long, global = true)]
    no_pins: bool,
    /// Also write each plot as PNG (needs `rsvg-convert`, Debian package librsvg2-bin).
    #[arg(long, global = true)]
    png: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a study file with the master, then write each case's metrics and plots and the
    /// study's report.md into its output folder.
    Run {
        study: PathBuf,
        /// Cases run in parallel.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Run only shard I of N of the cases (I/N).
        #[arg(long)]
        shard: Option<master::sweep::Shard>,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Run a study at several communication steps with the same cases (cosim converge) with
    /// its metrics, and write convergence.csv and convergence.md into its output folder.
    Converge {
        study: PathBuf,
        #[command(flatten)]
        args: master::converge::ConvergeArgs,
        /// Cases run in parallel.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Metrics (JSON on stdout and `<out>/<name>.metrics.json`) and plots of one results CSV.
    Analyze {
        csv: PathBuf,
        /// Output folder (default: the CSV's folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Name for titles and files (default: the CSV's stem).
        #[arg(long)]
        name: Option<String>,
    },
    /// Two finished ensembles side by side, point by point (or every point against a baseline
    /// point): each probability and mean of both with its 95 % interval and n, the difference
    /// B − A with its 95 % interval (Newcombe for probabilities, Welch for means) and a verdict.
    /// Prints the Markdown, or writes compare.md and compare.csv into --out and nothing else.
    Compare {
        /// Output folder A of a finished ensemble (the reference).
        a: PathBuf,
        /// Output folder B (default with --baseline: A itself).
        b: Option<PathBuf>,
        /// Compare every point of B with this point of A.
        #[arg(long)]
        baseline: Option<String>,
        /// Write compare.md and compare.csv into this folder (created if missing).
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Print the table of compare.csv instead of the Markdown.
        #[arg(long, conflicts_with = "out")]
        csv: bool,
    },
    /// A Markdown report of a master output folder.
    Report {
        dir: PathBuf,
        #[arg(long)]
        title: Option<String>,
        /// Sweep plot: the case value on the x axis...
        #[arg(long)]
        sweep_x: Option<String>,
        /// ...one line per value of this case value...
        #[arg(long)]
        sweep_group: Option<String>,
        /// ...and this metric (a field of Metrics) on the y axis.
        #[arg(long, default_value = "wall_contact_time")]
        sweep_metric: String,
    },
}

fn load_config(cli: &Cli) -> Result<Config, String> {
    let mut cfg = match &cli.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => Config::default(),
    };
    if cli.rig && cli.config.is_none() {
        cfg.setup = Setup::rig();
    }
    if cli.no_pins {
        cfg.setup = cfg.setup.without_pins();
    }
    Ok(cfg)
}

/// Why `pinstudy` stops, and its exit code (studies::Error::exit_code; 1 for the rest).
struct Failure(String, u8);

impl From<String> for Failure {
    fn from(msg: String) -> Failure {
        Failure(msg, 1)
    }
}

impl From<studies::Error> for Failure {
    fn from(e: studies::Error) -> Failure {
        Failure(e.to_string(), e.exit_code())
    }
}

fn run(cli: &Cli) -> Result<(), Failure> {
    let cfg = load_config(cli)?;
    let e = Failure::from;
    match &cli.cmd {
        Cmd::Run { study, jobs, shard, output: OutputArgs { out, force, resume } } => {
            let opts = master::sweep::StudyOptions {
                jobs: (*jobs).max(1),
                shard: *shard,
                out: out.clone(),
                progress: true,
                force: *force,
                resume: *resume,
                ..Default::default()
            };
            let outcome = studies::runner::run(study, &opts, cli.png).map_err(e)?;
            for r in &outcome.runs {
                for f in &r.figures {
                    println!("{}: {} ({})", r.name, f.path.display(), f.caption);
                }
            }
            println!("report: {}", outcome.report.display());
            if outcome.failed > 0 {
                return Err(format!("{} case(s) failed; see the report", outcome.failed).into());
            }
        }
        Cmd::Converge { study, args, jobs, output: OutputArgs { out, force, resume } } => {
            let opts = master::sweep::StudyOptions {
                jobs: (*jobs).max(1),
                out: out.clone(),
                progress: true,
                force: *force,
                resume: *resume,
                ..Default::default()
            };
            let c = studies::runner::converge(study, &args.steps, &opts, args.tolerance()).map_err(e)?;
            for line in master::converge::summary(&c.rows) {
                println!("{line}");
            }
            println!("convergence: {} and {}", c.table.display(), c.out_dir.join("convergence.md").display());
        }
        Cmd::Analyze { csv, out, name } => {
            let dir = out.clone().unwrap_or_else(|| csv.parent().unwrap_or(Path::new(".")).to_path_buf());
            let name = name
                .clone()
                .unwrap_or_else(|| csv.file_stem().map_or("run".into(), |s| s.to_string_lossy().into()));
            let table = Table::from_path(csv).map_err(e)?;
            let m = Metrics::compute(&table, &cfg.layout, &cfg.setup, &cfg.options).map_err(e)?;
            let json = serde_json::to_string_pretty(&m).map_err(|x| x.to_string())?;
            std::fs::create_dir_all(&dir).map_err(|x| format!("{}: {x}", dir.display()))?;
            let mpath = dir.join(format!("{name}.metrics.json"));
            std::fs::write(&mpath, &json).map_err(|x| format!("{}: {x}", mpath.display()))?;
            println!("{json}");
            let figs = plots::run_plots(&table, &cfg.layout, &cfg.setup, &m, &name, &dir).map_err(e)?;
            for f in &figs {
                eprintln!("{}: {}", f.caption, f.path.display());
            }
            if cli.png {
                plots::to_png(&figs).map_err(|e| e.to_string())?;
            }
            eprintln!("metrics: {}", mpath.display());
        }
        Cmd::Compare { a, b, baseline, out, csv } => {
            let c = comparison(a, b.as_deref(), baseline.as_deref()).map_err(e)?;
            match out {
                Some(dir) => {
                    for p in studies::compare_report::write(&c, dir).map_err(e)? {
                        println!("{}", p.display());
                    }
                }
                None if *csv => print!("{}", studies::compare_report::csv(&c)),
                None => print!("{}", studies::compare_report::markdown(&c)),
            }
        }
        Cmd::Report { dir, title, sweep_x, sweep_group, sweep_metric } => {
            // An ensemble's folder (after a run or `cosim merge`): its statistics and plots,
            // the same page the run wrote.
            if let Some(outcome) = ensemble_folder(dir) {
                let outcome = outcome.map_err(|x| x.to_string())?;
                let copy = dir.join(master::output::STUDY_COPY);
                let mut analysis = studies::runner::Analysis::of_file(&copy).map_err(e)?;
                if title.is_some() {
                    analysis.title = title.clone();
                }
                let page = studies::ensemble_report::write(&outcome, &analysis, &copy, cli.png).map_err(e)?;
                println!("{}", page.display());
                return Ok(());
            }
            let plots_dir = dir.join("plots");
            // Each case as its study set it up (the no-pins case has no pins), as `run` does.
            let study = folder_study(dir);
            let setup_of = |name: &str| -> Option<(Setup, String)> {
                let (s, mds) = study.as_ref()?;
                let k = (0..s.case_count()).find(|&k| s.case(k).name == name)?;
                let setup = studies::analysis::setup_for(s, mds, &s.case(k), &cfg.layout).ok()?;
                Some((setup, studies::analysis::plot_name(s, name)))
            };
            let runs = report::collect_runs_with(
                dir,
                &cfg.layout,
                &setup_of,
                &cfg.setup,
                &cfg.options,
                Some(&plots_dir),
            )
            .map_err(e)?;
            let mut figures = Vec::new();
            if let Some(x) = sweep_x {
                let pts = report::sweep_points(&runs, x, sweep_group.as_deref(), sweep_metric).map_err(e)?;
                let path = plots_dir.join(format!("sweep-{sweep_metric}.svg"));
                let labels = SweepLabels {
                    x: x.clone(),
                    y: sweep_metric.clone(),
                    group: sweep_group.clone().unwrap_or_else(|| "runs".into()),
                };
                plots::sweep(&pts, &labels, &format!("{sweep_metric} against {x}"), &path).map_err(e)?;
                figures.push(Figure { caption: format!("{sweep_metric} against {x}"), path });
            }
            let title = title.clone().unwrap_or_else(|| format!("Study {}", dir.display()));
            let rep = StudyReport {
                title,
                description: study.as_ref().map_or(String::new(), |(s, _)| {
                    let notes = studies::analysis::description_of(&dir.join(master::output::STUDY_COPY));
                    studies::introduction::introduction(s, &notes)
                }),
                runs,
                figures,
                options: cfg.options.clone(),
            };
            if cli.png {
                let all = rep.figures.iter().chain(rep.runs.iter().flat_map(|r| r.figures.iter()));
                plots::to_png(all).map_err(e)?;
            }
            let page = dir.join("report.md");
            report::write(&rep, &page).map_err(e)?;
            println!("{}", page.display());
        }
    }
    Ok(())
}

/// `compare A B` by point name, or every point of B (default A) against A's `baseline`.
fn comparison(a: &Path, b: Option<&Path>, baseline: Option<&str>) -> studies::Result<Comparison> {
    let ea = Ensemble::read(a)?;
    let eb = match b {
        Some(b) => Ensemble::read(b)?,
        None if baseline.is_some() => ea.clone(),
        None => {
            return Err(studies::Error::Invalid(
                "compare needs a second folder, or --baseline POINT to compare the points of one".into(),
            ))
        }
    };
    match baseline {
        Some(p) => compare::against_baseline(ea, eb, p),
        None => Ok(compare::by_name(ea, eb)),
    }
}

/// The study a master output folder was written by: its copy (`study.toml`), its paths resolved
/// against the study file the manifest names; `None` if either is missing or no longer loads.
type FolderStudy = (
    master::study::Study,
    std::collections::HashMap<String, std::sync::Arc<master::model_description::ModelDescription>>,
);

fn folder_study(dir: &Path) -> Option<FolderStudy> {
    let manifest = master::output::Manifest::read(dir).ok()??;
    let text = std::fs::read_to_string(dir.join(master::output::STUDY_COPY)).ok()?;
    let study = master::study::Study::parse(&text, &manifest.study_file).ok()?;
    let mds = study.model_descriptions().ok()?;
    Some((study, mds))
}

/// PNG beside each SVG.
/// The folder's sweep, when it is an ensemble's (a random design).
fn ensemble_folder(dir: &Path) -> Option<master::Result<master::sweep::StudyOutcome>> {
    if !dir.join(master::output::MANIFEST).exists() {
        return None;
    }
    let outcome = master::sweep::StudyOutcome::of_folder(dir);
    match &outcome {
        Ok(o) if o.study.sweep.as_ref().is_some_and(|s| s.design().is_some()) => Some(outcome),
        Ok(_) => None,
        Err(_) => Some(outcome),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(msg, code)) => {
            eprintln!("pinstudy: {msg}");
            ExitCode::from(code)
        }
    }
}
