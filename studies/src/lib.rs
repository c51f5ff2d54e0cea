//! Rotor-specific post-processing of co-simulation runs (the master knows nothing of rotors).
//!
//! * [`table`]: a results CSV as named `f64` columns (time first).
//! * [`metrics`]: run metrics of a rotor in a retainer bearing with pins ([`metrics::Metrics`]).
//! * [`plots`]: orbit, radius, speed and sweep plots as SVG.
//! * [`report`]: a Markdown page gathering a study's runs.
//! * [`analysis`]: what a study file asks of pinstudy (`[analysis]`) and each case's geometry.
//! * [`runner`]: run a study file through the master and analyse every case.
//! * [`ensemble_report`]: the report of a random ensemble (whose rotor metrics [`runner`] computes
//!   in memory as each case runs and hands to the master as the case's outcomes): its
//!   probabilities, distributions and sensitivity indices.
//! * [`compare`], [`compare_report`]: two ensembles (or each point with a baseline) side by
//!   side, each difference with its 95 % interval and a verdict.
//! * [`introduction`]: a report's introduction, generated from the study (its points, values
//!   and draws), the header comment after it as the author's notes.
//! * [`ensemble_plots`]: the ensemble's plots (probability against a parameter, ECDFs,
//!   convergence, Sobol' bars, divergence of two nearby runs).
//!
//! Column names follow docs/fmus.md (`rotor.x`, `pins.pin[1].protrusion`, ...); the instance
//! names are set in [`metrics::Layout`], the geometry in [`metrics::Setup`].
#![forbid(unsafe_code)]

pub mod analysis;
mod chart;
pub mod compare;
pub mod compare_report;
mod csv_table;
mod difference;
mod ensemble;
pub mod ensemble_plots;
pub mod ensemble_report;
pub mod introduction;
mod legend;
pub mod metrics;
pub mod plots;
pub mod report;
mod report_text;
pub mod runner;
// The SVG reader of the integration tests, for the plots' unit tests too.
#[cfg(test)]
#[path = "../tests/svg/mod.rs"]
mod svg_test;
pub mod table;

pub use metrics::{Layout, Metrics, Options, Setup};
pub use table::Table;

/// Errors of this crate; each names the file or column involved.
#[derive(Debug)]
pub enum Error {
    /// Writing results failed.
    Io {
        /// What was being done, with the path (`writing out/report.md`).
        what: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An input (a results CSV) could not be read.
    Unreadable {
        /// What was being done, with the path (`opening out/results.csv`).
        what: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A results CSV that is not a table of numbers: no header, a row of the wrong length, a
    /// field that is not a number.
    Csv {
        /// The file (or the source named by the reader).
        path: String,
        /// The CSV line of the fault, when the reader knows it.
        line: Option<u64>,
        /// What is wrong.
        message: String,
    },
    /// The results have no column of this name (a variable that was not recorded).
    MissingColumn(String),
    /// Input that cannot be used (a study file that does not parse, a folder that is not a
    /// study's output, a value the study lacks), with the message to show.
    Invalid(String),
    /// Drawing or converting a plot failed.
    Plot {
        /// The SVG or PNG file being written.
        path: String,
        /// The plotting library's (or `rsvg-convert`'s) message.
        message: String,
    },
    /// Bad input at a place in a user's file (a study's `[analysis]`).
    Input {
        /// The user's file.
        file: String,
        /// 1-based line of the fault.
        line: usize,
        /// 1-based column of the fault.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// From the master: a study that does not load, a run that could not go on.
    Master(master::Error),
    /// A case ended too early to be analysed.
    Failed(String),
}

impl Error {
    /// The exit code of `pinstudy`, by cosim's table (master/README.md, "Exit codes"): 1 a run
    /// failed, 2 bad input, 4 writing results failed, and the master's own code for its errors.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Master(e) => e.exit_code() as u8,
            Error::Failed(_) => 1,
            Error::Input { .. }
            | Error::Unreadable { .. }
            | Error::Csv { .. }
            | Error::MissingColumn(_)
            | Error::Invalid(_) => 2,
            Error::Io { .. } | Error::Plot { .. } => 4,
        }
    }
}

impl From<master::Error> for Error {
    fn from(e: master::Error) -> Self {
        Error::Master(e)
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Io { what, source } | Error::Unreadable { what, source } => write!(f, "{what}: {source}"),
            Error::Csv { path, line: Some(l), message } => write!(f, "{path}:{l}: {message}"),
            Error::Csv { path, line: None, message } => write!(f, "{path}: {message}"),
            Error::MissingColumn(c) => write!(f, "the results have no column `{c}`"),
            Error::Invalid(m) => write!(f, "{m}"),
            Error::Plot { path, message } => write!(f, "plotting {path}: {message}"),
            Error::Master(e) => write!(f, "{e}"),
            Error::Failed(m) => write!(f, "{m}"),
            Error::Input { file, line, column, message } => write!(f, "{file}:{line}:{column}: {message}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } | Error::Unreadable { source, .. } => Some(source),
            Error::Master(e) => Some(e),
            _ => None,
        }
    }
}

/// The result of this crate's functions, with its [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn io_err(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
    let what = what.into();
    move |source| Error::Io { what, source }
}
