//! Rotor-specific post-processing of co-simulation runs (the master knows nothing of rotors).
//!
//! * [`table`]: a results CSV as named `f64` columns (time first).
//! * [`metrics`]: run metrics of a rotor in a retainer bearing with pins ([`metrics::Metrics`]).
//! * [`plots`]: orbit, radius, speed and sweep plots as SVG.
//! * [`report`]: a Markdown page gathering a study's runs.
//! * [`analysis`]: what a study file asks of pinstudy (`[analysis]`) and each case's geometry.
//! * [`runner`]: run a study file through the master and analyse every case.
//! * [`ensemble`], [`ensemble_report`]: metrics of random ensembles computed as each case runs,
//!   and the report of their probabilities, distributions and sensitivity indices.
//! * [`compare`], [`compare_report`]: two ensembles (or each point with a baseline) side by
//!   side, each difference with its interval ([`difference`]) and a verdict.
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
pub mod csv_table;
pub mod difference;
pub mod ensemble;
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
        what: String,
        source: std::io::Error,
    },
    /// An input (a results CSV) could not be read.
    Unreadable {
        what: String,
        source: std::io::Error,
    },
    Csv {
        path: String,
        line: Option<u64>,
        message: String,
    },
    MissingColumn(String),
    Invalid(String),
    Plot {
        path: String,
        message: String,
    },
    /// Bad input at a place in a user's file (a study's `[analysis]`).
    Input {
        file: String,
        line: usize,
        column: usize,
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

pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn io_err(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
    let what = what.into();
    move |source| Error::Io { what, source }
}
