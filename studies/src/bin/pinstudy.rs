//! `pinstudy`: rotor post-processing of master output folders.
//!
//! `pinstudy analyze run.csv` prints a run's metrics as JSON and writes its plots;
//! `pinstudy report OUT_DIR` gathers a study folder (results.csv or cases/*.csv) into
//! `OUT_DIR/report.md` with plots in `OUT_DIR/plots/`, plus a sweep plot on request;
//! `pinstudy compare A B` sets two ensembles' statistics side by side.
#![forbid(unsafe_code)]

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use master::cli_args::{LogArgs, OutputArgs, RunArgs, RunCaseArgs, RunFlags, EXIT_CODES};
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
    about = "Metrics, plots and reports of rotor runs recorded by the co-simulation master",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(flatten)]
    log: LogArgs,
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
        #[command(flatten)]
        run: RunArgs,
    },
    /// One case of a study, for `run --isolate` (prints the case's table row).
    #[command(hide = true)]
    RunCase(RunCaseArgs),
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

/// Why pinstudy stops, and its exit code (cosim's table: master/README.md, "Exit codes").
struct Failure {
    code: u8,
    message: String,
}

impl From<studies::Error> for Failure {
    fn from(e: studies::Error) -> Self {
        Failure { code: e.exit_code(), message: e.to_string() }
    }
}

impl From<master::Error> for Failure {
    fn from(e: master::Error) -> Self {
        studies::Error::from(e).into()
    }
}

/// Bad input (exit 2), as cosim's.
fn bad_input(message: String) -> Failure {
    Failure { code: 2, message }
}

type Outcome = Result<(), Failure>;

fn run(cli: &Cli) -> Outcome {
    let cfg = load_config(cli).map_err(bad_input)?;
    match &cli.cmd {
        Cmd::Run { study, run } => run_study(study, run, cli.png),
        Cmd::RunCase(args) => {
            let copy = args.out.join(master::output::STUDY_COPY);
            // The child computes the parent's metrics of its case: they are columns of its row.
            let observers = |study: &master::study::Study, mds: &_| {
                studies::runner::case_observers(study, mds, &copy)
                    .map_err(|e| master::Error::Usage(e.to_string()))
            };
            Ok(args.run(&observers)?)
        }
        Cmd::Converge { study, args, jobs, output: OutputArgs { out, force, resume } } => {
            let flags = RunFlags {
                jobs: *jobs,
                out: out.clone(),
                force: *force,
                resume: *resume,
                ..RunFlags::default()
            };
            let (opts, signals) = flags.study_options()?;
            let c = studies::runner::converge(study, &args.steps, &opts, args.tolerance());
            interrupted(&signals)?;
            let c = c?;
            for line in master::converge::summary(&c.rows) {
                println!("{line}");
            }
            println!("convergence: {} and {}", c.table.display(), c.out_dir.join("convergence.md").display());
            Ok(())
        }
        Cmd::Analyze { csv, out, name } => analyze(cli, &cfg, csv, out.as_deref(), name.as_deref()),
        Cmd::Compare { a, b, baseline, out, csv } => {
            let c = comparison(a, b.as_deref(), baseline.as_deref())?;
            match out {
                Some(dir) => {
                    for p in studies::compare_report::write(&c, dir)? {
                        println!("{}", p.display());
                    }
                }
                None if *csv => print!("{}", studies::compare_report::csv(&c)),
                None => print!("{}", studies::compare_report::markdown(&c)),
            }
            Ok(())
        }
        Cmd::Report { dir, title, sweep_x, sweep_group, sweep_metric } => {
            let sweep = sweep_x.as_ref().map(|x| (x.as_str(), sweep_group.as_deref(), sweep_metric.as_str()));
            report_folder(cli, &cfg, dir, title.as_deref(), sweep)
        }
    }
}

/// `pinstudy run`: the study with the master, then every case's metrics and plots, and the
/// report.
fn run_study(study: &Path, run: &RunArgs, png: bool) -> Outcome {
    let (mut opts, signals) = run.flags()?.study_options()?;
    // pinstudy's runs are long and it has always shown their progress.
    opts.progress = true;
    let outcome = studies::runner::run(study, &opts, png);
    interrupted(&signals)?;
    let outcome = outcome?;
    for r in &outcome.runs {
        for f in &r.figures {
            println!("{}: {} ({})", r.name, f.path.display(), f.caption);
        }
    }
    println!("report: {}", outcome.report.display());
    if outcome.failed > 0 {
        return Err(Failure {
            code: 1,
            message: format!("{} case(s) failed; see the report", outcome.failed),
        });
    }
    Ok(())
}

/// Exit 130 or 143 once SIGINT or SIGTERM stopped the run, as cosim's.
fn interrupted(signals: &master::cli_args::Signals) -> Outcome {
    match signals.caught() {
        Some((name, code)) => Err(Failure {
            code,
            message: format!("interrupted by {name}; run again with --resume to finish"),
        }),
        None => Ok(()),
    }
}

/// `pinstudy analyze`: one results CSV's metrics and plots.
fn analyze(cli: &Cli, cfg: &Config, csv: &Path, out: Option<&Path>, name: Option<&str>) -> Outcome {
    let dir = out.map_or_else(|| csv.parent().unwrap_or(Path::new(".")).to_path_buf(), Path::to_path_buf);
    let name = name
        .map(str::to_string)
        .unwrap_or_else(|| csv.file_stem().map_or("run".into(), |s| s.to_string_lossy().into()));
    let table = Table::from_path(csv)?;
    let m = Metrics::compute(&table, &cfg.layout, &cfg.setup, &cfg.options)?;
    let json = serde_json::to_string_pretty(&m).map_err(|x| Failure { code: 70, message: x.to_string() })?;
    let written = |x: std::io::Error, p: &Path| Failure { code: 4, message: format!("{}: {x}", p.display()) };
    std::fs::create_dir_all(&dir).map_err(|x| written(x, &dir))?;
    let mpath = dir.join(format!("{name}.metrics.json"));
    std::fs::write(&mpath, &json).map_err(|x| written(x, &mpath))?;
    println!("{json}");
    let figs = plots::run_plots(&table, &cfg.layout, &cfg.setup, &m, &name, &dir)?;
    for f in &figs {
        eprintln!("{}: {}", f.caption, f.path.display());
    }
    if cli.png {
        plots::to_png(&figs)?;
    }
    eprintln!("metrics: {}", mpath.display());
    Ok(())
}

/// `pinstudy report DIR`: the report of a master output folder, with a sweep plot of `sweep`
/// (x, group, metric) on request.
fn report_folder(
    cli: &Cli,
    cfg: &Config,
    dir: &Path,
    title: Option<&str>,
    sweep: Option<(&str, Option<&str>, &str)>,
) -> Outcome {
    if !dir.is_dir() {
        return Err(bad_input(format!(
            "{}: not a folder (an output folder of cosim or pinstudy)",
            dir.display()
        )));
    }
    // An ensemble's folder (after a run or `cosim merge`): its statistics and plots,
    // the same page the run wrote.
    if let Some(outcome) = ensemble_folder(dir) {
        let outcome = outcome?;
        let copy = dir.join(master::output::STUDY_COPY);
        let mut analysis = studies::runner::Analysis::of_file(&copy)?;
        if title.is_some() {
            analysis.title = title.map(str::to_string);
        }
        let page = studies::ensemble_report::write(&outcome, &analysis, &copy, cli.png)?;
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
    let runs =
        report::collect_runs_with(dir, &cfg.layout, &setup_of, &cfg.setup, &cfg.options, Some(&plots_dir))?;
    let mut figures = Vec::new();
    if let Some((x, group, metric)) = sweep {
        let pts = report::sweep_points(&runs, x, group, metric)?;
        let path = plots_dir.join(format!("sweep-{metric}.svg"));
        let labels = SweepLabels {
            x: x.to_string(),
            y: metric.to_string(),
            group: group.unwrap_or("runs").to_string(),
        };
        plots::sweep(&pts, &labels, &format!("{metric} against {x}"), &path)?;
        figures.push(Figure { caption: format!("{metric} against {x}"), path });
    }
    let title = title.map_or_else(|| format!("Study {}", dir.display()), str::to_string);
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
        plots::to_png(all)?;
    }
    let page = dir.join("report.md");
    report::write(&rep, &page)?;
    println!("{}", page.display());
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
    master::crash::install();
    // One struct with cosim's run flags, but pinstudy's default of 2 jobs: its studies are the
    // rotor's, whose sweeps a laptop runs two at a time.
    let command = Cli::command().mut_subcommand("run", |c| c.mut_arg("jobs", |a| a.default_value("2")));
    let cli = Cli::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit());
    cli.log.install();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { code, message }) => {
            eprintln!("pinstudy: {message}");
            ExitCode::from(code)
        }
    }
}
