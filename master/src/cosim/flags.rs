//! `cosim`'s command line: the commands and their flags. What `pinstudy` shares with it (the
//! run flags, `-v`/`-q`, `run-case`, the exit codes) is in `master::cli_args`.

use clap::{Args, Parser, Subcommand};
use master::cli_args::{LogArgs, OutputArgs, RunArgs, RunCaseArgs, EXIT_CODES};
use master::instance::trace::TraceArgs;
use std::marker::PhantomData;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "cosim", version, about = "FMI 2.0 and 3.0 co-simulation master", after_help = EXIT_CODES)]
pub struct Cli {
    #[command(flatten)]
    pub log: LogArgs,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a study file (one run, or every case of its sweep).
    Run {
        study: PathBuf,
        #[command(flatten)]
        run: RunArgs,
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
    RunCase(RunCaseArgs),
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
    RunSsp(RunSspArgs),
    /// Run one FMU alone, without a study file, into the CSV and summary a study writes.
    RunSingle(RunSingleArgs),
    /// Unit-test an FMU with a case file (input signals, expected outputs).
    Test {
        fmu: PathBuf,
        cases: PathBuf,
        #[command(flatten)]
        trace: TraceArgs,
    },
}

/// `--start`, `--stop` and `--step` of `run-ssp` and `run-single`, whose help texts name each
/// command's own defaults (given by `H`).
#[derive(Args)]
pub struct Span<H: SpanHelp> {
    #[arg(long, help = H::START)]
    pub start: Option<f64>,
    #[arg(long, help = H::STOP)]
    pub stop: Option<f64>,
    #[arg(long, help = H::STEP)]
    pub step: Option<f64>,
    #[arg(skip)]
    _help: PhantomData<H>,
}

/// The help texts of a [`Span`] (as clap shows a doc comment: one line, no final period).
pub trait SpanHelp {
    const START: Option<&'static str>;
    const STOP: Option<&'static str>;
    const STEP: &'static str;
}

/// `run-ssp`: the SSP gives the span.
pub struct SspSpan;
impl SpanHelp for SspSpan {
    const START: Option<&'static str> = None;
    const STOP: Option<&'static str> = None;
    const STEP: &'static str =
        "Communication step (default: the SSP's annotation, cosim's or OSP's, or its FixedStepMaster)";
}

/// `run-single`: the FMU's DefaultExperiment gives it.
pub struct SingleSpan;
impl SpanHelp for SingleSpan {
    const START: Option<&'static str> = Some("Default: the FMU's DefaultExperiment (else 0)");
    const STOP: Option<&'static str> = Some("Default: the FMU's DefaultExperiment (else start + 1)");
    const STEP: &'static str =
        "Communication step. Default: the FMU's DefaultExperiment, else (stop - start) / 500";
}

/// `cosim run-ssp`'s flags.
#[derive(Args)]
pub struct RunSspArgs {
    pub ssp: PathBuf,
    #[command(flatten)]
    pub span: Span<SspSpan>,
    /// gauss-seidel, jacobi or adaptive (default: the cosim annotation's, else jacobi).
    #[arg(long)]
    pub algorithm: Option<String>,
    /// Apply only the parameter sets of this name.
    #[arg(long)]
    pub parameter_set: Option<String>,
    /// Output folder (default: `results/<SSP file stem>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Empty an output folder that holds another study's results, instead of refusing it.
    #[arg(long)]
    pub force: bool,
    /// Turn on the FMUs' own debug logging (loggingOn = true).
    #[arg(long)]
    pub fmu_logging: bool,
}

/// `cosim run-single`'s flags.
#[derive(Args)]
pub struct RunSingleArgs {
    pub fmu: PathBuf,
    #[command(flatten)]
    pub span: Span<SingleSpan>,
    /// Passed to fmi2SetupExperiment.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Set a parameter or input before initialization: NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Drive an input with a signal: NAME=SIGNAL, a number or a TOML inline table such as
    /// '{ pulse = 3.0, width = 0.01, amplitude = 100 }' (repeatable).
    #[arg(long = "input", value_name = "NAME=SIGNAL")]
    pub input: Vec<String>,
    /// Record these variables (repeatable; default: every output).
    #[arg(long, value_name = "NAME")]
    pub record: Vec<String>,
    /// Record every Nth communication point (and the last).
    #[arg(long)]
    pub every: Option<u64>,
    /// Output folder (default: `results/<FMU file stem>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Turn on the FMU's own debug logging (loggingOn = true).
    #[arg(long)]
    pub fmu_logging: bool,
    #[command(flatten)]
    pub trace: TraceArgs,
}
