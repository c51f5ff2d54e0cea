//! Positions in a user's TOML file (a study, a `cosim test` case file): byte spans turned into
//! 1-based line and column, values carrying theirs, and toml's parse errors as located
//! [`Error::File`]s (`file:line:column: message`).

use crate::error::Error;
use std::ops::Range;
use std::path::Path;

/// A name or value with its position in the study file.
#[derive(Debug, Clone, PartialEq)]
pub struct Located<T> {
    /// The name or value.
    pub value: T,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

/// Turns byte spans into 1-based line and column.
pub struct Lines {
    starts: Vec<usize>,
}

impl Lines {
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Lines { starts }
    }

    pub fn at(&self, offset: usize) -> (usize, usize) {
        let line = self.starts.partition_point(|&s| s <= offset);
        let col = offset - self.starts[line.saturating_sub(1)] + 1;
        (line.max(1), col)
    }

    pub fn locate<T>(&self, span: Range<usize>, value: T) -> Located<T> {
        let (line, column) = self.at(span.start);
        Located { value, line, column }
    }
}

/// A toml parse error as a located file error.
pub fn toml_error(file: &Path, lines: &Lines, e: &toml::de::Error) -> Error {
    let (line, column) = e.span().map(|s| lines.at(s.start)).unwrap_or((0, 0));
    Error::file(file, line, column, e.message().trim().to_string(), None)
}
