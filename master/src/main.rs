//! `cosim`: the co-simulation master's command line.

use clap::{Parser, Subcommand};
use master::archive::Limits;
use master::cli_args::OutputArgs;
use master::error::Error;
use master::instance::trace::{Trace, TraceArgs};
use master::instance::{Fmu, Instance, InstanceOptions, StepOutcome};
use master::model_description::{readable, Causality, ModelDescription, Value};
use master::study::Study;
use master::sweep::{run_study, Shard, StudyOptions};
use master::system::{RunOptions, RunStatus};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

const EXIT_CODES: &str = "Exit codes (every command):
  0    success: every run completed or ended cleanly (fmi2Terminated, terminateSimulation); every check or
       expectation passed
  1    a run failed: an FMU returned an error or fatal status or could not be instantiated (`check`:
       the smoke run failed; `test`: a case could not finish)
  2    bad input: a study, case, SSP or FMU file missing, unreadable or wrong (archive, XML,
       binary, names, values), or the command line
  3    `test`: the FMU ran but an expectation failed
  4    I/O error writing results
  70   internal error of cosim itself (a bug)
  130  interrupted by SIGINT, 143 by SIGTERM (the rows so far are written)";

#[derive(Parser)]
#[command(name = "cosim", version, about = "FMI 2.0 and 3.0 co-simulation master", after_help = EXIT_CODES)]
struct Cli {
    /// More log output (-v: FMU debug messages, -vv: trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a study file (one run, or every case of its sweep).
    Run {
        study: PathBuf,
        /// Cases run in parallel (sweeps).
        #[arg(long, short, default_value_t = 1)]
        jobs: usize,
        /// Run only shard I of N of the sweep's cases (case k when k mod N = I-1); `auto`
        /// takes I and N from a Slurm job array or a Kubernetes Indexed Job.
        #[arg(long)]
        shard: Option<String>,
        /// The number of shards, with `--shard auto` under Kubernetes (or to override Slurm's).
        #[arg(long)]
        shards: Option<usize>,
        #[command(flatten)]
        output: OutputArgs,
        /// Run each case in a child process, so that a crashing FMU fails only its case.
        #[arg(long)]
        isolate: bool,
        /// With --isolate: a case whose child runs longer than this many seconds of wall time is
        /// stopped (SIGTERM, then SIGKILL after 5 s) and `failed`. No default: how long a case
        /// may take depends on its FMUs; a hung child is also stopped by SIGINT/SIGTERM.
        #[arg(long, value_name = "SECONDS")]
        case_timeout: Option<f64>,
        /// Turn on the FMUs' own debug logging (loggingOn = true).
        #[arg(long)]
        fmu_logging: bool,
        #[command(flatten)]
        trace: TraceArgs,
    },
    /// Run a study at several communication steps with the same cases (an ensemble included),
    /// each into OUT/step-H, and compare every statistic with the finest step's:
    /// OUT/convergence.csv (docs: master/src/converge.rs).
    Converge {
        study: PathBuf,
        #[command(flatten)]
        args: master::converge::ConvergeArgs,
        /// Cases run in parallel.
        #[arg(long, short, default_value_t = 1)]
        jobs: usize,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Join the shards of a sweep (sweep-shard-I-of-N.csv in one or more folders) into the
    /// study's sweep.csv, statistics.csv and sensitivity.csv, in the first folder.
    Merge {
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// One case of a study, for `run --isolate` (prints the case's table row).
    #[command(hide = true)]
    RunCase {
        study: PathBuf,
        #[arg(long)]
        index: usize,
        #[arg(long)]
        out: PathBuf,
        /// The parent's `--fmu-logging`.
        #[arg(long)]
        fmu_logging: bool,
    },
    /// Check an FMU (archive, modelDescription.xml, binary, a short smoke run), or a study file
    /// (names, connections, every value a case can set against the FMUs' ranges; nothing is
    /// instantiated).
    Check { path: PathBuf },
    /// Show an FMU's variables, defaults, ranges and capabilities.
    Info {
        fmu: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Write a study (its base values, or one case of its sweep) as an SSP 1.0 archive that
    /// libcosim, fmpy and OMSimulator read.
    ExportSsp {
        study: PathBuf,
        /// The archive to write (SYSTEM.ssp).
        #[arg(short, long)]
        output: PathBuf,
        /// Export this case of the study's sweep (default: the base values).
        #[arg(long)]
        case: Option<String>,
        /// Parameter values in .ssv files (resources/INSTANCE.ssv) instead of inline.
        #[arg(long)]
        ssv: bool,
    },
    /// Run an SSP (.ssp archive or .ssd file) with the step, stop or algorithm given here
    /// (`cosim run SYSTEM.ssp` takes them from the SSP).
    RunSsp {
        ssp: PathBuf,
        #[arg(long)]
        start: Option<f64>,
        #[arg(long)]
        stop: Option<f64>,
        /// Communication step (default: the SSP's annotation, cosim's or OSP's, or its
        /// FixedStepMaster).
        #[arg(long)]
        step: Option<f64>,
        /// gauss-seidel, jacobi or adaptive (default: the cosim annotation's, else jacobi).
        #[arg(long)]
        algorithm: Option<String>,
        /// Apply only the parameter sets of this name.
        #[arg(long)]
        parameter_set: Option<String>,
        /// Output folder (default: `results/<SSP file stem>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Empty an output folder that holds another study's results, instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Turn on the FMUs' own debug logging (loggingOn = true).
        #[arg(long)]
        fmu_logging: bool,
    },
    /// Run one FMU alone, without a study file, into the CSV and summary a study writes.
    RunSingle {
        fmu: PathBuf,
        /// Default: the FMU's DefaultExperiment (else 0).
        #[arg(long)]
        start: Option<f64>,
        /// Default: the FMU's DefaultExperiment (else start + 1).
        #[arg(long)]
        stop: Option<f64>,
        /// Communication step. Default: the FMU's DefaultExperiment, else (stop - start) / 500.
        #[arg(long)]
        step: Option<f64>,
        /// Passed to fmi2SetupExperiment.
        #[arg(long)]
        tolerance: Option<f64>,
        /// Set a parameter or input before initialization: NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Drive an input with a signal: NAME=SIGNAL, a number or a TOML inline table such as
        /// '{ pulse = 3.0, width = 0.01, amplitude = 100 }' (repeatable).
        #[arg(long = "input", value_name = "NAME=SIGNAL")]
        input: Vec<String>,
        /// Record these variables (repeatable; default: every output).
        #[arg(long, value_name = "NAME")]
        record: Vec<String>,
        /// Record every Nth communication point (and the last).
        #[arg(long)]
        every: Option<u64>,
        /// Output folder (default: `results/<FMU file stem>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Turn on the FMU's own debug logging (loggingOn = true).
        #[arg(long)]
        fmu_logging: bool,
        #[command(flatten)]
        trace: TraceArgs,
    },
    /// Unit-test an FMU with a case file (input signals, expected outputs).
    Test {
        fmu: PathBuf,
        cases: PathBuf,
        #[command(flatten)]
        trace: TraceArgs,
    },
}

struct StderrLog {
    level: log::LevelFilter,
}

impl log::Log for StderrLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= self.level
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            let lvl = match r.level() {
                log::Level::Error => "error",
                log::Level::Warn => "warning",
                log::Level::Info => "info",
                log::Level::Debug => "debug",
                log::Level::Trace => "trace",
            };
            eprintln!("{lvl}: {}", r.args());
        }
    }
    fn flush(&self) {}
}

fn main() -> ExitCode {
    master::crash::install();
    let cli = Cli::parse();
    let level = if cli.quiet {
        log::LevelFilter::Error
    } else {
        match cli.verbose {
            0 => log::LevelFilter::Warn,
            1 => log::LevelFilter::Debug,
            _ => log::LevelFilter::Trace,
        }
    };
    let logger: &'static StderrLog = Box::leak(Box::new(StderrLog { level }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level);
    }
    let code = match cli.command {
        Command::Run {
            study,
            jobs,
            shard,
            shards,
            output: OutputArgs { out, force, resume },
            isolate,
            case_timeout,
            fmu_logging,
            trace,
        } => {
            let shard = match shard.as_deref().map(|s| match s {
                "auto" => Shard::auto(|k| std::env::var(k).ok(), shards),
                s => s.parse::<Shard>(),
            }) {
                None => None,
                Some(Ok(s)) => Some(s),
                Some(Err(e)) => {
                    eprintln!("error: --shard: {e}");
                    return ExitCode::from(2);
                }
            };
            let case_timeout = match case_timeout {
                None => None,
                Some(t) if t.is_finite() && t > 0.0 && isolate => Some(std::time::Duration::from_secs_f64(t)),
                Some(t) if isolate => {
                    eprintln!("error: --case-timeout {t}: give a positive number of seconds");
                    return ExitCode::from(2);
                }
                Some(_) => {
                    eprintln!(
                        "error: --case-timeout needs --isolate (a case in this process cannot be stopped)"
                    );
                    return ExitCode::from(2);
                }
            };
            let run_opts = RunFlags { jobs, shard, out, force, resume, isolate, case_timeout, fmu_logging };
            trace.around(|t| run(study, run_opts, t))
        }
        Command::Converge { study, args, jobs, output: OutputArgs { out, force, resume } } => {
            let flags = RunFlags {
                jobs,
                shard: None,
                out,
                force,
                resume,
                isolate: false,
                case_timeout: None,
                fmu_logging: false,
            };
            let tol = args.tolerance();
            converge(study, args.steps, tol, flags)
        }
        Command::Merge { dirs } => merge(dirs),
        Command::RunCase { study, index, out, fmu_logging } => {
            let cancel = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                let _ = signal_hook::flag::register(sig, cancel.clone());
            }
            let run = RunOptions { logging_on: fmu_logging, cancel: Some(cancel), ..RunOptions::default() };
            match master::child::child_main(&study, index, &out, run) {
                Ok(()) => 0,
                Err(e) => fail(&e),
            }
        }
        Command::Check { path } if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) => {
            check_study(path)
        }
        Command::Check { path } => check(path),
        Command::Info { fmu, json } => info(fmu, json),
        Command::ExportSsp { study, output, case, ssv } => export_ssp(&study, &output, case, ssv),
        Command::RunSsp { ssp, start, stop, step, algorithm, parameter_set, out, force, fmu_logging } => {
            let opts =
                master::ssp::ImportOptions { start, stop, step, algorithm, parameter_set, out: out.clone() };
            run_ssp(&ssp, &opts, force, fmu_logging)
        }
        Command::RunSingle {
            fmu,
            start,
            stop,
            step,
            tolerance,
            set,
            input,
            record,
            every,
            out,
            fmu_logging,
            trace,
        } => {
            let single = master::study::Single {
                fmu,
                start,
                stop,
                step,
                tolerance,
                set,
                inputs: input,
                record,
                every,
                out,
            };
            trace.around(|t| run_single(&single, fmu_logging, t))
        }
        Command::Test { fmu, cases, trace } => trace.around(|t| test(fmu, cases, t)),
    };
    ExitCode::from(code)
}

fn fail(e: &Error) -> u8 {
    eprintln!("error: {e}");
    e.exit_code() as u8
}

struct RunFlags {
    jobs: usize,
    shard: Option<Shard>,
    out: Option<PathBuf>,
    force: bool,
    resume: bool,
    isolate: bool,
    case_timeout: Option<std::time::Duration>,
    fmu_logging: bool,
}

/// The run options of `cosim run` and `cosim converge`: SIGINT and SIGTERM stop the cases at
/// their next step (a second one kills at once); `--isolate` runs each case in a child.
/// Also returns the SIGINT and SIGTERM flags, which the exit code reports.
type Signalled = (Arc<AtomicBool>, Arc<AtomicBool>);

fn study_options(f: RunFlags) -> std::result::Result<(StudyOptions, Signalled), u8> {
    // SIGINT and SIGTERM stop the cases at their next step (a second one kills at once).
    let (int, term) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
    let cancel = Arc::new(AtomicBool::new(false));
    for (sig, flag, code) in
        [(signal_hook::consts::SIGINT, &int, 130), (signal_hook::consts::SIGTERM, &term, 143)]
    {
        // Registered before the flag, so only a signal after the first one shuts down.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, code, cancel.clone());
        let _ = signal_hook::flag::register(sig, flag.clone());
        let _ = signal_hook::flag::register(sig, cancel.clone());
    }
    let isolate = match f.isolate.then(std::env::current_exe) {
        None => None,
        Some(Ok(exe)) => Some(exe),
        Some(Err(e)) => return Err(fail(&Error::io("finding the cosim binary for --isolate", e))),
    };
    let opts = StudyOptions {
        jobs: f.jobs.max(1),
        shard: f.shard,
        out: f.out,
        run: RunOptions {
            logging_on: f.fmu_logging,
            cancel: Some(cancel),
            case_timeout: f.case_timeout,
            ..RunOptions::default()
        },
        progress: std::io::stderr().is_terminal(),
        observer: None,
        force: f.force,
        resume: f.resume,
        isolate,
    };
    Ok((opts, (int, term)))
}

/// `cosim converge`: the study at each step, and convergence.csv.
fn converge(study: PathBuf, steps: Vec<f64>, tol: master::converge::Tolerance, f: RunFlags) -> u8 {
    if let Some(problem) = unreadable_study(&study) {
        eprintln!("error: {problem}");
        return 2;
    }
    let study = match master::load::study(&study) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let (opts, _) = match study_options(f) {
        Ok(o) => o,
        Err(code) => return code,
    };
    match master::converge::converge(&study, &steps, &opts, tol) {
        Ok(c) => {
            for (h, o) in &c.runs {
                println!(
                    "step {}: {} cases -> {}",
                    master::converge::number(*h),
                    o.ran + o.resumed,
                    o.out_dir.display()
                );
            }
            for line in master::converge::summary(&c.rows) {
                println!("{line}");
            }
            println!("convergence table: {}", c.table.display());
            0
        }
        Err(e) => fail(&e),
    }
}

fn run(study: PathBuf, f: RunFlags, trace: Option<&Trace>) -> u8 {
    if let Some(problem) = unreadable_study(&study) {
        eprintln!("error: {problem}");
        return 2;
    }
    match master::load::study(&study) {
        Ok(s) => run_loaded(s, f, trace),
        Err(e) => fail(&e),
    }
}

/// [`run`] of a study already loaded (from a file, or from an SSP with `run-ssp`'s options).
fn run_loaded(study: master::study::Study, f: RunFlags, trace: Option<&Trace>) -> u8 {
    let (mut opts, (int, term)) = match study_options(f) {
        Ok(o) => o,
        Err(code) => return code,
    };
    opts.run.trace = trace.cloned();
    let outcome = match run_study(&study, &opts) {
        Ok(o) => o,
        Err(e) => return fail(&e),
    };
    // A long sweep prints its failures and a count, not a line per case.
    let many = outcome.ran > 20;
    for c in &outcome.cases {
        let r = &c.report;
        if many && r.status.is_ok() {
            continue;
        }
        let what = match &r.status {
            RunStatus::Completed => "completed".to_string(),
            RunStatus::Terminated { instance } => {
                format!("ended early by `{instance}` (fmi2Terminated, fmi3 terminateSimulation)")
            }
            RunStatus::Failed(_) => "FAILED".to_string(),
            RunStatus::Interrupted => "interrupted".to_string(),
            s @ RunStatus::Crashed { .. } => format!("CRASHED ({})", s.crash_text().unwrap_or_default()),
        };
        println!(
            "{}{}: {what} at t = {} after {} steps in {:.3} s{}",
            if study.sweep.is_some() { format!("case {} ", c.index) } else { String::new() },
            c.name(),
            r.end_time,
            r.steps,
            r.wall_time.as_secs_f64(),
            c.csv.as_ref().map_or(String::new(), |p| format!(" -> {}", p.display()))
        );
        if let RunStatus::Failed(e) = &r.status {
            eprintln!("error: {e}");
        }
    }
    if many {
        println!("{} cases run, {} failed", outcome.ran, outcome.failed());
    }
    if let Some(t) = &outcome.table {
        println!("sweep table: {}", t.display());
    }
    for (what, p) in [("statistics", &outcome.statistics), ("sensitivity", &outcome.sensitivity)] {
        if let Some(p) = p {
            println!("{what}: {}", p.display());
        }
    }
    if outcome.resumed > 0 {
        println!("{} cases kept from the earlier run (--resume)", outcome.resumed);
    }
    let signal = if term.load(Ordering::Relaxed) {
        Some(("SIGTERM", 143))
    } else if int.load(Ordering::Relaxed) {
        Some(("SIGINT", 130))
    } else {
        None
    };
    if let Some((name, code)) = signal {
        eprintln!(
            "interrupted by {name}: {} cases finished, {} left `interrupted` in {}; run again with --resume to finish",
            outcome.finished,
            outcome.interrupted,
            outcome.out_dir.display()
        );
        return code;
    }
    if outcome.failed() > 0 {
        eprintln!("{} of {} runs failed", outcome.failed(), outcome.ran);
        1
    } else {
        0
    }
}

fn merge(dirs: Vec<PathBuf>) -> u8 {
    match master::merge::merge(&dirs) {
        Ok(m) => {
            println!("{} cases merged: {}", m.cases, m.table.display());
            for p in [&m.statistics, &m.sensitivity].into_iter().flatten() {
                println!("{}", p.display());
            }
            if !m.failed.is_empty() {
                let shown: Vec<String> = m.failed.iter().take(20).map(|k| k.to_string()).collect();
                eprintln!("warning: {} cases failed or crashed: {}", m.failed.len(), shown.join(", "));
            }
            0
        }
        Err(e) => fail(&e),
    }
}

/// Why `path` cannot be a study file, when it cannot: a missing or unreadable input, or one that
/// is not text, is bad input (exit 2), not an I/O error writing results (exit 4). An FMU given
/// to `run` by mistake gets a pointer to the commands that take one.
fn unreadable_study(path: &Path) -> Option<String> {
    let shown = path.display();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return Some(format!("{shown}: cannot read the study file: {e}")),
    };
    let zip = bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06");
    if master::ssp::is_ssp(path) {
        // An SSP archive (or SSD) is read as one (Study::load).
        return None;
    }
    if zip {
        return Some(format!(
            "{shown}: not a TOML study file but a zip archive (an FMU?): `cosim info {shown}` or `cosim check {shown}` look at an FMU, `cosim run` takes a study file"
        ));
    }
    std::str::from_utf8(&bytes).err().map(|e| {
        format!("{shown}: not a TOML study file: not UTF-8 text (byte {} is invalid)", e.valid_up_to() + 1)
    })
}

/// `cosim info x.fmu | head` closes the pipe early: end quietly as other command-line tools
/// do, rather than panic in `println!`. Only for the commands that just print (`info`,
/// `check`); a run must keep going and flush its results.
fn quiet_on_closed_stdout() {
    // SAFETY: restores the default disposition of one signal; no handler is involved.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
}

/// `cosim check STUDY.toml`: what `cosim run` checks before it instantiates anything.
fn check_study(path: PathBuf) -> u8 {
    quiet_on_closed_stdout();
    if let Some(problem) = unreadable_study(&path) {
        eprintln!("error: {problem}");
        return 2;
    }
    let checked = (|| -> master::Result<(Study, master::system::SystemSpec)> {
        let mut study = master::load::study(&path)?;
        let mds = study.model_descriptions()?;
        study.check_sweep(&mds)?;
        let spec = study.spec(&mds, &[])?;
        Ok((study, spec))
    })();
    let (study, spec) = match checked {
        Ok(x) => x,
        Err(e) => return fail(&e),
    };
    // The spec's warnings (unconnected inputs, values that differ) went to the log already.
    let cases = study.sweep.as_ref().map_or(1, |s| s.len());
    println!(
        "[ ok ] {}: {} instances, {} connections, {cases} case{}; every name, connection and value \
         within the FMUs' declared ranges",
        path.display(),
        spec.instances.len(),
        spec.connections.len(),
        if cases == 1 { "" } else { "s" }
    );
    0
}

fn check(path: PathBuf) -> u8 {
    quiet_on_closed_stdout();
    let mut problems = 0;
    let say = |ok: bool, what: &str| println!("[{}] {what}", if ok { " ok " } else { "FAIL" });
    match master::archive::entry_names(&path) {
        Ok(names) => say(true, &format!("archive: zip with {} entries", names.len())),
        Err(e) => {
            say(false, &format!("archive: {e}"));
            return 2;
        }
    }
    let fmu = match Fmu::load(&path) {
        Ok(f) => f,
        Err(e) => {
            say(false, &e.to_string());
            return fail(&e);
        }
    };
    say(true, "archive: unpacked safely (no absolute paths, `..`, links; within the size limit)");
    let md = &fmu.md;
    say(
        true,
        &format!(
            "modelDescription.xml: FMI {} model `{}`, {} variables",
            md.fmi_version,
            md.model_name,
            md.variables.len()
        ),
    );
    for w in &md.warnings {
        say(false, &format!("modelDescription.xml: {w}"));
        problems += 1;
    }
    for l in md.lint() {
        say(false, &format!("modelDescription.xml: {l}"));
        problems += 1;
    }
    say(
        true,
        &format!("binary: {} loaded", fmu.binary.strip_prefix(&fmu.dir).unwrap_or(&fmu.binary).display()),
    );
    if fmu.missing_functions.is_empty() {
        say(
            true,
            if md.is_fmi3() {
                "binary: all 75 FMI 3.0 functions exported"
            } else {
                "binary: all 34 FMI 2.0 co-simulation functions exported"
            },
        );
    } else {
        say(false, &format!("binary: missing {}", fmu.missing_functions.join(", ")));
        problems += 1;
    }
    // Smoke run: instantiate, initialize, 10 steps, terminate.
    let de = md.default_experiment.clone().unwrap_or_default();
    let start = de.start_time.unwrap_or(0.0);
    let step = de
        .step_size
        .or_else(|| de.stop_time.map(|s| (s - start) / 100.0))
        .filter(|h| *h > 0.0)
        .unwrap_or(1e-3);
    // The DefaultExperiment's stop time is passed on, as `cosim run` does (an FMU may need
    // `stopTimeDefined`); the ten steps then stay within it.
    let stop = de.stop_time.filter(|s| *s > start);
    let step = stop.map_or(step, |s| step.min((s - start) / 10.0));
    let smoke = (|| -> master::Result<String> {
        let mut inst = Instance::new(&fmu, "smoke", InstanceOptions::default())?;
        inst.setup_experiment(de.tolerance, start, stop)?;
        inst.enter_initialization_mode()?;
        inst.exit_initialization_mode()?;
        let outputs: Vec<_> = md.outputs().cloned().collect();
        let mut t = start;
        for k in 0..10 {
            if let StepOutcome::Discarded { .. } = inst.do_step(t, step)? {
                return Ok(format!("ended by the FMU after {k} steps"));
            }
            t = start + (k + 1) as f64 * step;
        }
        for o in &outputs {
            inst.get(o)?;
        }
        inst.terminate()?;
        Ok(format!("10 steps of {step} from t = {start}, {} outputs read", outputs.len()))
    })();
    match smoke {
        Ok(m) => say(true, &format!("smoke run: {m}")),
        Err(e) => {
            say(false, &format!("smoke run: {e}"));
            return 1;
        }
    }
    if problems > 0 {
        println!("{problems} problem(s) found");
        2
    } else {
        println!("all checks passed");
        0
    }
}

fn info(path: PathBuf, json: bool) -> u8 {
    quiet_on_closed_stdout();
    // Only the XML is needed: it is read from the archive without unpacking anything (an
    // archive that inflates to gigabytes costs nothing here) and no binary is loaded (a
    // library's constructors run on load, and `info` must be safe on an untrusted FMU).
    let md = master::archive::read_model_description(&path, &Limits::default())
        .and_then(|xml| ModelDescription::parse(&xml, &path));
    match md {
        Ok(md) if json => {
            println!("{}", serde_json::to_string_pretty(&info_json(&md)).unwrap_or_default());
            0
        }
        Ok(md) => {
            print_info(&md);
            0
        }
        Err(e) => fail(&e),
    }
}

/// A value as a person reads it: numbers through [`readable`], strings quoted.
fn shown(v: &Value) -> String {
    match v {
        Value::Real(x) => readable(*x),
        other => other.to_string(),
    }
}

fn opt_num(x: Option<f64>) -> String {
    x.map(readable).unwrap_or_else(|| "-".into())
}

const CATEGORIES: [Causality; 6] = [
    Causality::Parameter,
    Causality::CalculatedParameter,
    Causality::Input,
    Causality::Output,
    Causality::Local,
    Causality::Independent,
];

fn print_info(md: &ModelDescription) {
    println!("model:      {}", md.model_name);
    println!("FMI:        {}", md.fmi_version);
    println!("guid:       {}", md.guid);
    if let Some(t) = &md.generation_tool {
        println!("generator:  {t}");
    }
    if let Some(d) = &md.description {
        println!("about:      {d}");
    }
    if md.co_simulation.is_none() {
        println!("co-simulation: none (no <CoSimulation> element: cosim cannot run this FMU)");
    }
    if let Some(cs) = &md.co_simulation {
        println!("co-simulation: modelIdentifier {}", cs.model_identifier);
        for (n, v) in capabilities(md, cs) {
            println!("  {n} = {v}");
        }
    }
    if let Some(d) = &md.default_experiment {
        println!(
            "default experiment: start {} stop {} step {} tolerance {}",
            opt_num(d.start_time),
            opt_num(d.stop_time),
            opt_num(d.step_size),
            opt_num(d.tolerance)
        );
    }
    println!();
    println!(
        "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} description",
        "name", "causality", "variability", "type", "start", "min", "max", "unit"
    );
    for c in CATEGORIES {
        for v in md.variables.iter().filter(|v| v.causality == c) {
            println!(
                "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} {}",
                v.name,
                causality(v),
                v.variability.to_string(),
                v.type_name(md.is_fmi3()),
                v.start.as_ref().map(shown).unwrap_or_default(),
                v.min.map(shown_min).unwrap_or_default(),
                v.max.map(readable).unwrap_or_default(),
                v.unit.clone().unwrap_or_default(),
                v.description.clone().unwrap_or_default()
            );
        }
    }
    // Listed like the others, with why cosim leaves them alone in place of the description.
    for u in &md.unmoved {
        println!(
            "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} not moved by cosim: {}",
            u.name,
            u.causality.to_string(),
            u.variability.to_string(),
            u.ty,
            u.start.clone().unwrap_or_default(),
            "",
            "",
            "",
            u.reason
        );
    }
    for w in &md.warnings {
        println!("warning: {w}");
    }
}

/// The causality as the file writes it: FMI 3.0's `structuralParameter` is a parameter to the
/// master, but shown as such.
fn causality(v: &master::model_description::ScalarVariable) -> String {
    if v.structural {
        "structuralParameter".into()
    } else {
        v.causality.to_string()
    }
}

/// A lower bound for the table: `> 0` for `f64::MIN_POSITIVE`, how an exporter writes an open
/// bound at 0 (the XML has no open bounds), instead of 2.22507385851e-308.
fn shown_min(x: f64) -> String {
    if x == f64::MIN_POSITIVE {
        "> 0".into()
    } else {
        readable(x)
    }
}

/// The capability flags, spelled as the FMU's version spells them.
fn capabilities(
    md: &ModelDescription,
    cs: &master::model_description::CoSimulation,
) -> Vec<(&'static str, bool)> {
    if md.is_fmi3() {
        return vec![
            ("canHandleVariableCommunicationStepSize", cs.can_handle_variable_communication_step_size),
            ("canGetAndSetFMUState", cs.can_get_and_set_fmu_state),
            ("canSerializeFMUState", cs.can_serialize_fmu_state),
            ("canBeInstantiatedOnlyOncePerProcess", cs.can_be_instantiated_only_once_per_process),
            ("needsExecutionTool", cs.needs_execution_tool),
            ("providesDirectionalDerivatives", cs.provides_directional_derivative),
            ("hasEventMode", cs.has_event_mode),
            ("providesIntermediateUpdate", cs.provides_intermediate_update),
            ("mightReturnEarlyFromDoStep", cs.might_return_early),
        ];
    }
    vec![
        ("canHandleVariableCommunicationStepSize", cs.can_handle_variable_communication_step_size),
        ("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state),
        ("canSerializeFMUstate", cs.can_serialize_fmu_state),
        ("canBeInstantiatedOnlyOncePerProcess", cs.can_be_instantiated_only_once_per_process),
        ("canInterpolateInputs", cs.can_interpolate_inputs),
        ("needsExecutionTool", cs.needs_execution_tool),
        ("providesDirectionalDerivative", cs.provides_directional_derivative),
    ]
}

/// `cosim info --json`: the same facts as the table, numbers as JSON numbers (null when absent
/// or not finite), start values in their own type.
fn info_json(md: &ModelDescription) -> serde_json::Value {
    use serde_json::json;
    let num = |x: Option<f64>| x.filter(|x| x.is_finite()).map_or(serde_json::Value::Null, |x| json!(x));
    let start = |v: &Option<Value>| match v {
        None => serde_json::Value::Null,
        Some(Value::Real(x)) => num(Some(*x)),
        Some(Value::Integer(i)) => json!(i),
        Some(Value::Boolean(b)) => json!(b),
        Some(Value::String(s)) => json!(s),
    };
    let variables: Vec<serde_json::Value> = CATEGORIES
        .iter()
        .flat_map(|c| md.variables.iter().filter(move |v| v.causality == *c))
        .map(|v| {
            json!({
                "name": v.name,
                "valueReference": v.value_reference,
                "causality": causality(v),
                "variability": v.variability.to_string(),
                "initial": v.initial().map(|i| i.to_string()),
                "type": v.type_name(md.is_fmi3()),
                "array": v.element.as_ref().map(|e| json!({"name": e.array, "offset": e.offset, "length": e.len})),
                "start": start(&v.start),
                "min": num(v.min),
                "max": num(v.max),
                "unit": v.unit,
                "description": v.description,
            })
        })
        .collect();
    let de = md.default_experiment.as_ref();
    json!({
        "model": md.model_name,
        "fmiVersion": md.fmi_version,
        "guid": md.guid,
        "generationTool": md.generation_tool,
        "description": md.description,
        "coSimulation": md.co_simulation.as_ref().map(|cs| {
            let mut m = serde_json::Map::new();
            m.insert("modelIdentifier".into(), json!(cs.model_identifier));
            for (n, v) in capabilities(md, cs) {
                m.insert(n.into(), json!(v));
            }
            serde_json::Value::Object(m)
        }),
        "defaultExperiment": de.map(|d| json!({
            "startTime": num(d.start_time),
            "stopTime": num(d.stop_time),
            "stepSize": num(d.step_size),
            "tolerance": num(d.tolerance),
        })),
        "variables": variables,
        "warnings": md.warnings,
        "unmoved": md.unmoved.iter().map(|u| json!({
            "name": u.name,
            "valueReference": u.value_reference,
            "causality": u.causality.to_string(),
            "variability": u.variability.to_string(),
            "type": u.ty,
            "start": u.start,
            "description": u.description,
            "reason": u.reason,
        })).collect::<Vec<_>>(),
    })
}

/// `cosim export-ssp`.
fn export_ssp(study: &Path, output: &Path, case: Option<String>, ssv: bool) -> u8 {
    if let Some(problem) = unreadable_study(study) {
        eprintln!("error: {problem}");
        return 2;
    }
    let study = match master::load::study(study) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    match master::ssp::export(&study, &master::ssp::ExportOptions { case, ssv }, output) {
        Ok(x) => {
            for w in &x.warnings {
                log::warn!("{w}");
            }
            println!(
                "{}: case {}, {} components, {} connections, {} parameter values -> {}",
                study.name,
                x.case,
                x.components,
                x.connections,
                x.parameters,
                x.path.display()
            );
            0
        }
        Err(e) => fail(&e),
    }
}

/// `cosim run-ssp`: the SSP's study with the command line's experiment, run as `cosim run` runs
/// a study file (written beside the unpacked SSP).
fn run_ssp(ssp: &Path, opts: &master::ssp::ImportOptions, force: bool, fmu_logging: bool) -> u8 {
    if let Err(e) = std::fs::File::open(ssp) {
        eprintln!("error: {}: cannot read the SSP: {e}", ssp.display());
        return 2;
    }
    // Loaded as `cosim run` loads an SSP (so messages name the SSP, not a generated file), with
    // the experiment given here.
    let study = match master::ssp::load(ssp, opts) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let stem = ssp.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("ssp".into());
    let out = Some(opts.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&stem)));
    run_loaded(
        study,
        RunFlags {
            jobs: 1,
            shard: None,
            out,
            force,
            resume: false,
            isolate: false,
            case_timeout: None,
            fmu_logging,
        },
        None,
    )
}

/// `cosim run-single`: one FMU, no study file; the CSV and summary.json of a study's run.
fn run_single(single: &master::study::Single, fmu_logging: bool, trace: Option<&Trace>) -> u8 {
    if let Err(e) = std::fs::File::open(&single.fmu) {
        eprintln!("error: {}: cannot read the FMU: {e}", single.fmu.display());
        return 2;
    }
    let study = match Study::single(single) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let spec = match study.model_descriptions().and_then(|mds| study.spec(&mds, &[])) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let csv = study.output_dir.join("results.csv");
    let opts = RunOptions { logging_on: fmu_logging, trace: trace.cloned(), ..RunOptions::default() };
    let report = match master::system::simulate(&spec, &opts, Some(&csv), &mut |_| {}) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let summary = master::summary::Summary::new(&study.name, "base", &[], &spec, &report, Some(&csv));
    if let Err(e) = summary.write(&study.output_dir.join("summary.json")) {
        return fail(&e);
    }
    let what = match &report.status {
        RunStatus::Completed => "completed".to_string(),
        RunStatus::Terminated { instance } => {
            format!("ended early by `{instance}` (fmi2Terminated, fmi3 terminateSimulation)")
        }
        other => other.label().to_uppercase(),
    };
    println!(
        "{}: {what} at t = {} after {} steps in {:.3} s -> {}",
        study.name,
        readable(report.end_time),
        report.steps,
        report.wall_time.as_secs_f64(),
        csv.display()
    );
    match &report.status {
        RunStatus::Failed(e) => {
            eprintln!("error: {e}");
            1
        }
        s if s.is_ok() => 0,
        _ => 1,
    }
}

fn test(fmu: PathBuf, cases: PathBuf, trace: Option<&Trace>) -> u8 {
    let reports = match master::harness::run_cases(&fmu, &cases, trace) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let (mut passed, mut failed, mut errors) = (0, 0, 0);
    for r in &reports {
        if let Some(e) = &r.error {
            errors += 1;
            println!("ERROR {}: {e}", r.name);
        } else if r.failures.is_empty() {
            passed += 1;
            println!("ok    {} ({} checks)", r.name, r.checked);
        } else {
            failed += 1;
            println!("FAIL  {} ({} of {} checks failed)", r.name, r.failed.max(r.failures.len()), r.checked);
        }
        // One line per expectation that failed, at its worst point.
        for f in &r.failures {
            println!("      {f}");
        }
    }
    println!("{passed} passed, {} failed", failed + errors);
    if errors > 0 {
        1
    } else if failed > 0 {
        3
    } else {
        0
    }
}
