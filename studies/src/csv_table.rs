//! A CSV file (`statistics.csv`, `sensitivity.csv`, `sweep.csv`) as a header and rows of strings,
//! for the reports and plots that read a study folder back.

use crate::{Error, Result};
use std::path::Path;

/// A CSV file as a header and rows of strings.
pub struct Csv {
    pub(crate) header: Vec<String>,
    pub(crate) rows: Vec<Vec<String>>,
}

impl Csv {
    /// Reads the CSV file at `path`, its first line as the header.
    pub fn read(path: &Path) -> Result<Csv> {
        let mut rd =
            csv::Reader::from_path(path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        let header = rd
            .headers()
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?
            .iter()
            .map(String::from)
            .collect();
        let rows = rd
            .records()
            .map(|r| r.map(|r| r.iter().map(String::from).collect()))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        Ok(Csv { header, rows })
    }

    pub(crate) fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}
