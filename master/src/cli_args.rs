//! What `cosim` and `pinstudy` share on the command line: the flags of a study run, the log
//! flags, the hidden `run-case` command of `--isolate` and the exit codes, so that each is
//! declared, checked and documented once.

use crate::child::ObserversFor;
use crate::error::{Error, Result};
use crate::sweep::{Shard, StudyOptions};
use crate::system::RunOptions;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The exit codes of both programs, in short for their `--help`; the table in
/// master/README.md ("Exit codes") documents them.
pub const EXIT_CODES: &str = "Exit codes (every command):
  0    success: every run completed or ended cleanly (fmi2Terminated, terminateSimulation); every check or
       expectation passed
  1    a run failed: an FMU returned an error or fatal status or could not be instantiated (`check`:
       the smoke run failed; `test`: a case could not finish)
  2    bad input: a study, case, SSP or FMU file missing, unreadable or wrong (archive, XML,
       binary, names, values), or the command line
  3    `cosim test`: the FMU ran but an expectation failed
  4    I/O error writing results
  70   internal error of the program itself (a bug)
  130  interrupted by SIGINT, 143 by SIGTERM (the rows so far are written)";

/// Where a run writes, and what it does with a folder that already holds results.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Output folder (default: the study's `[output]` dir; `converge`: one folder per step inside).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace what an earlier run of cosim wrote in the output folder, instead of refusing it.
    #[arg(long)]
    pub force: bool,
    /// Keep the cases already final in the output folder's table and run the rest.
    #[arg(long)]
    pub resume: bool,
}

/// The flags of `cosim run` and `pinstudy run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Cases run in parallel (sweeps).
    #[arg(long, short, default_value_t = 1)]
    pub jobs: usize,
    /// Run only shard I of N of the sweep's cases (case k when k mod N = I-1); `auto`
    /// takes I and N from a Slurm job array or a Kubernetes Indexed Job.
    #[arg(long)]
    pub shard: Option<String>,
    /// The number of shards, with `--shard auto` under Kubernetes (or to override Slurm's).
    #[arg(long)]
    pub shards: Option<usize>,
    #[command(flatten)]
    #[allow(missing_docs)] // flattened: its flags are documented
    pub output: OutputArgs,
    /// Run each case in a child process, so that a crashing FMU fails only its case.
    #[arg(long)]
    pub isolate: bool,
    /// With --isolate: a case whose child runs longer than this many seconds of wall time is
    /// stopped (SIGTERM, then SIGKILL after 5 s) and `failed`. No default: how long a case
    /// may take depends on its FMUs; a hung child is also stopped by SIGINT/SIGTERM.
    #[arg(long, value_name = "SECONDS")]
    pub case_timeout: Option<f64>,
    /// Turn on the FMUs' own debug logging (loggingOn = true).
    #[arg(long)]
    pub fmu_logging: bool,
}

impl RunArgs {
    /// The flags checked: `--shard` parsed (`auto` from the environment), `--case-timeout` a
    /// positive number and only with `--isolate`. The errors are usage errors (exit 2).
    pub fn flags(&self) -> Result<RunFlags> {
        let shard = match self.shard.as_deref() {
            None => None,
            Some("auto") => Some(Shard::auto(|k| std::env::var(k).ok(), self.shards)),
            Some(s) => Some(s.parse::<Shard>()),
        };
        let shard = shard.transpose().map_err(|e| Error::Usage(format!("--shard: {e}")))?;
        let case_timeout = match self.case_timeout {
            None => None,
            // A case in this process cannot be stopped, only a child can.
            Some(_) if !self.isolate => {
                return Err(Error::Usage(
                    "--case-timeout needs --isolate (a case in this process cannot be stopped)".into(),
                ))
            }
            Some(t) if t.is_finite() && t > 0.0 => Some(Duration::from_secs_f64(t)),
            Some(t) => {
                return Err(Error::Usage(format!("--case-timeout {t}: give a positive number of seconds")))
            }
        };
        let OutputArgs { out, force, resume } = self.output.clone();
        Ok(RunFlags {
            jobs: self.jobs,
            shard,
            out,
            force,
            resume,
            isolate: self.isolate,
            case_timeout,
            fmu_logging: self.fmu_logging,
        })
    }
}

/// A run's flags once checked ([`RunArgs::flags`]); the commands that take fewer flags
/// (`converge`, `run-ssp`) leave the others at their defaults.
#[derive(Debug, Clone, Default)]
pub struct RunFlags {
    /// Cases run side by side (at least 1).
    pub jobs: usize,
    /// Only this shard's cases.
    pub shard: Option<Shard>,
    /// The output folder, instead of the study's.
    pub out: Option<PathBuf>,
    /// Empty a folder that holds another study's results.
    pub force: bool,
    /// Keep the final cases of the folder's table.
    pub resume: bool,
    /// Each case in a child process of this program (its hidden `run-case` command).
    pub isolate: bool,
    /// With `isolate`: the wall time a case's child may take.
    pub case_timeout: Option<Duration>,
    /// loggingOn = true for every FMU.
    pub fmu_logging: bool,
}

/// The SIGINT and SIGTERM flags of a run, which its exit code reports.
#[derive(Debug, Clone, Default)]
pub struct Signals {
    int: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Signals {
    /// The signal that stopped the run, with its exit code (130, 143), if one did.
    pub fn caught(&self) -> Option<(&'static str, u8)> {
        if self.term.load(Ordering::Relaxed) {
            Some(("SIGTERM", 143))
        } else if self.int.load(Ordering::Relaxed) {
            Some(("SIGINT", 130))
        } else {
            None
        }
    }
}

impl RunFlags {
    /// The master's options for these flags. SIGINT and SIGTERM stop the cases at their next
    /// step (a second one ends the process at once); `isolate` runs each case in a child of
    /// this executable, which must therefore have the `run-case` command ([`RunCaseArgs`]).
    pub fn study_options(self) -> Result<(StudyOptions, Signals)> {
        let signals = Signals::default();
        let cancel = Arc::new(AtomicBool::new(false));
        for (sig, flag, code) in [
            (signal_hook::consts::SIGINT, &signals.int, 130),
            (signal_hook::consts::SIGTERM, &signals.term, 143),
        ] {
            // Registered before the flag, so only a signal after the first one shuts down.
            let _ = signal_hook::flag::register_conditional_shutdown(sig, code, cancel.clone());
            let _ = signal_hook::flag::register(sig, flag.clone());
            let _ = signal_hook::flag::register(sig, cancel.clone());
        }
        let isolate = match self.isolate.then(std::env::current_exe) {
            None => None,
            Some(Ok(exe)) => Some(exe),
            Some(Err(e)) => return Err(Error::io("finding this program's binary for --isolate", e)),
        };
        let opts = StudyOptions {
            jobs: self.jobs.max(1),
            shard: self.shard,
            out: self.out,
            run: RunOptions {
                logging_on: self.fmu_logging,
                cancel: Some(cancel),
                case_timeout: self.case_timeout,
                ..RunOptions::default()
            },
            progress: std::io::stderr().is_terminal(),
            observer: None,
            force: self.force,
            resume: self.resume,
            isolate,
        };
        Ok((opts, signals))
    }
}

/// The hidden `run-case` command: one case of a study, in the child process `--isolate` starts
/// (prints the case's progress and table row for the parent).
#[derive(Debug, Clone, clap::Args)]
pub struct RunCaseArgs {
    /// The study file the parent runs.
    pub study: PathBuf,
    /// The case's index.
    #[arg(long)]
    pub index: usize,
    /// The sweep's output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// The parent's `--fmu-logging`.
    #[arg(long)]
    pub fmu_logging: bool,
}

impl RunCaseArgs {
    /// Runs the case; SIGINT and SIGTERM (the parent's, on its own stop or `--case-timeout`)
    /// stop it at its next step. `observers` must be those of the parent's run, since the row
    /// carries their outcomes.
    pub fn run(&self, observers: ObserversFor) -> Result<()> {
        let cancel = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let _ = signal_hook::flag::register(sig, cancel.clone());
        }
        let run = RunOptions { logging_on: self.fmu_logging, cancel: Some(cancel), ..RunOptions::default() };
        crate::child::child_main(&self.study, self.index, &self.out, run, observers)
    }
}

/// `-v` and `-q`, global to every command.
#[derive(Debug, Clone, clap::Args)]
pub struct LogArgs {
    /// More log output (-v: FMU debug messages, -vv: trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true)]
    pub quiet: bool,
}

impl LogArgs {
    /// Sends the log (the master's and the FMUs' messages) to stderr at the level the flags
    /// ask for, as `warning: ...` lines.
    pub fn install(&self) {
        let level = match (self.quiet, self.verbose) {
            (true, _) => log::LevelFilter::Error,
            (false, 0) => log::LevelFilter::Warn,
            (false, 1) => log::LevelFilter::Debug,
            _ => log::LevelFilter::Trace,
        };
        let logger: &'static StderrLog = Box::leak(Box::new(StderrLog { level }));
        if log::set_logger(logger).is_ok() {
            log::set_max_level(level);
        }
    }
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
