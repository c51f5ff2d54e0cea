//! One error type for the library; every variant carries enough context to act on.

use std::fmt;
use std::path::PathBuf;

/// A problem in a user's file (study or test cases), located by file, line and column.
#[derive(Debug, Clone, PartialEq)]
pub struct FileError {
    /// The file.
    pub file: PathBuf,
    /// 1-based; 0 when the position is unknown.
    pub line: usize,
    /// 1-based; 0 when unknown.
    pub column: usize,
    /// What is wrong.
    pub message: String,
    /// E.g. "did you mean `rotor.omega`?".
    pub hint: Option<String>,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(h) = &self.hint {
            write!(f, " ({h})")?;
        }
        Ok(())
    }
}

/// A message the FMU logged through the callback.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    /// The FMI status the message was logged with.
    pub status: String,
    /// The FMU's category.
    pub category: String,
    /// The text.
    pub message: String,
}

impl fmt::Display for LogRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}] {}: {}", self.status, self.category, self.message)
    }
}

/// The FMU call that failed, with the FMU's own messages.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuCallError {
    /// The instance's name in the study.
    pub instance: String,
    /// The FMI function, e.g. `fmi2DoStep`.
    pub function: &'static str,
    /// What it returned.
    pub status: String,
    /// Simulation time of the call, when the caller knows it.
    pub time: Option<f64>,
    /// What the FMU logged before the failure.
    pub messages: Vec<LogRecord>,
}

impl fmt::Display for FmuCallError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "instance `{}`", self.instance)?;
        if let Some(t) = self.time {
            write!(f, " at t = {t}")?;
        }
        write!(f, ": {} returned {}", self.function, self.status)?;
        if self.messages.is_empty() {
            write!(f, " (the FMU logged nothing; with `--fmu-logging` it may say more)")?;
        }
        for m in &self.messages {
            write!(f, "\n  {m}")?;
        }
        Ok(())
    }
}

/// Every failure of the library, each with the context a user needs to act on it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Unsafe or unreadable `.fmu` archive.
    #[allow(missing_docs)] // the fields are the file and the message
    #[error("{}: {message}", path.display())]
    Archive { path: PathBuf, message: String },
    /// Malformed or unsupported `modelDescription.xml`.
    #[allow(missing_docs)] // the fields are the file, the XML line and the message
    #[error("{}: modelDescription.xml{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    ModelDescription { path: PathBuf, line: Option<usize>, message: String },
    /// Platform binary missing, not loadable, or missing functions.
    #[allow(missing_docs)] // the fields are the file and the message
    #[error("{}: {message}", path.display())]
    Binary { path: PathBuf, message: String },
    /// A user's file (study, test cases) is wrong.
    #[error("{0}")]
    File(Box<FileError>),
    /// An FMU call failed.
    #[error("{0}")]
    Fmu(Box<FmuCallError>),
    /// Misuse of the library API (e.g. an unknown variable name in the harness).
    #[error("{0}")]
    Usage(String),
    /// An FMU broke the standard in what it returned (a value or a status that FMI 2.0 does
    /// not allow there), as opposed to an FMU call that reported an error ([`Error::Fmu`]).
    #[error("{0}")]
    FmuMisbehaved(String),
    /// A failure of `cosim` itself (a poisoned lock, a state that cannot happen): a bug.
    #[error("internal error: {0}")]
    Internal(String),
    /// Reading or writing a file failed: what was being done, and the OS error.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// The library's result, [`Error`] by default.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Io`]: what was being done, and the OS error.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io { context: context.into(), source }
    }

    /// An [`Error::File`]: a problem at `line:column` of `file` (0 when unknown).
    pub fn file(
        file: impl Into<PathBuf>,
        line: usize,
        column: usize,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Self {
        Error::File(Box::new(FileError { file: file.into(), line, column, message: message.into(), hint }))
    }

    /// The process exit code documented for the CLI: 1 a run failed (an FMU error during a
    /// simulation, or an FMU that broke the standard), 2 bad input (files, FMUs that cannot be
    /// loaded, usage), 4 I/O error, 70 an internal error of `cosim` (`EX_SOFTWARE`).
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Fmu(_) | Error::FmuMisbehaved(_) => 1,
            Error::Io { .. } => 4,
            Error::Internal(_) => 70,
            _ => 2,
        }
    }
}

/// "did you mean `x`?" for the closest candidate, when one is reasonably close.
pub(crate) fn suggest<'a>(wanted: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        let score = strsim::jaro_winkler(wanted, c);
        if best.is_none_or(|(s, _)| score > s) {
            best = Some((score, c));
        }
    }
    match best {
        Some((score, c)) if score >= 0.7 => Some(format!("did you mean `{c}`?")),
        _ => None,
    }
}
