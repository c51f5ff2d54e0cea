//! A results CSV of the master as named `f64` columns: header `time,<instance>.<variable>,...`,
//! one row per recorded step. Booleans may be written `0/1` or `true/false`; `NaN`, `inf` and
//! empty fields are read as floats (empty = NaN) so a failed run's partial file still loads.

use crate::{Error, Result};
use std::io::Read;
use std::path::Path;

/// Named columns of equal length; column 0 is time.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl Table {
    /// Builds a table from columns (first = time); for synthetic data and tests.
    pub(crate) fn from_columns(names: Vec<String>, cols: Vec<Vec<f64>>) -> Result<Table> {
        if names.is_empty() || names.len() != cols.len() {
            return Err(Error::Invalid(format!("{} names for {} columns", names.len(), cols.len())));
        }
        let n = cols[0].len();
        if let Some((name, c)) = names.iter().zip(&cols).find(|(_, c)| c.len() != n) {
            return Err(Error::Invalid(format!("column `{name}` has {} rows, time has {n}", c.len())));
        }
        Ok(Table { names, cols })
    }

    /// Reads a CSV file.
    pub fn from_path(path: &Path) -> Result<Table> {
        let f = std::fs::File::open(path)
            .map_err(|source| Error::Unreadable { what: format!("opening {}", path.display()), source })?;
        Table::from_reader(f, &path.display().to_string())
    }

    /// Reads CSV text; `origin` names the source in error messages.
    pub(crate) fn from_reader<R: Read>(r: R, origin: &str) -> Result<Table> {
        let err = |line: Option<u64>, message: String| Error::Csv { path: origin.to_string(), line, message };
        let mut rd = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(r);
        let names: Vec<String> =
            rd.headers().map_err(|e| err(None, e.to_string()))?.iter().map(str::to_string).collect();
        if names.is_empty() || names[0].is_empty() {
            return Err(err(Some(1), "no header".into()));
        }
        let mut cols = vec![Vec::new(); names.len()];
        for rec in rd.records() {
            let rec = rec.map_err(|e| err(e.position().map(|p| p.line()), e.to_string()))?;
            let line = rec.position().map(|p| p.line());
            if rec.len() != names.len() {
                return Err(err(line, format!("{} fields, the header has {}", rec.len(), names.len())));
            }
            for (k, field) in rec.iter().enumerate() {
                let v = parse_value(field)
                    .ok_or_else(|| err(line, format!("column `{}`: cannot read `{field}`", names[k])))?;
                cols[k].push(v);
            }
        }
        Ok(Table { names, cols })
    }

    /// Column names, time first.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.cols[0].len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The time column (column 0, whatever its header says).
    pub fn time(&self) -> &[f64] {
        &self.cols[0]
    }

    /// A column by exact name.
    pub(crate) fn column(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|k| self.cols[k].as_slice())
    }

    /// A column by name, or an error naming it.
    pub fn require(&self, name: &str) -> Result<&[f64]> {
        self.column(name).ok_or_else(|| Error::MissingColumn(name.to_string()))
    }
}

/// A float, or a boolean as 0/1 (case-insensitive `true`/`false`); empty is NaN.
fn parse_value(s: &str) -> Option<f64> {
    if s.is_empty() {
        return Some(f64::NAN);
    }
    if s.eq_ignore_ascii_case("true") {
        return Some(1.0);
    }
    if s.eq_ignore_ascii_case("false") {
        return Some(0.0);
    }
    // Rust's parser takes `NaN`, `inf`, `-inf`, `infinity` in any case.
    s.parse::<f64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_numbers_and_both_boolean_spellings() {
        let text = "time,rotor.x,rotor.wall.contact,pins.inserted\n\
                    0,1e-3,0,false\n\
                    0.001,-2.5E-4,1,TRUE\n\
                    0.002,NaN,true,1\n";
        let t = Table::from_reader(text.as_bytes(), "mem").unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(t.time(), &[0.0, 0.001, 0.002]);
        assert_eq!(t.column("rotor.wall.contact").unwrap(), &[0.0, 1.0, 1.0]);
        assert_eq!(t.column("pins.inserted").unwrap(), &[0.0, 1.0, 1.0]);
        let x = t.column("rotor.x").unwrap();
        assert_eq!(x[1], -2.5e-4);
        assert!(x[2].is_nan());
        assert!(t.column("rotor.y").is_none());
        assert!(matches!(t.require("rotor.y"), Err(Error::MissingColumn(_))));
    }

    #[test]
    fn bad_field_names_line_and_column() {
        let text = "time,a\n0,1\n1,yes\n";
        let e = Table::from_reader(text.as_bytes(), "run.csv").unwrap_err().to_string();
        assert!(e.contains("run.csv:3") && e.contains("`a`") && e.contains("yes"), "{e}");
    }

    #[test]
    fn from_columns_checks_lengths() {
        assert!(
            Table::from_columns(vec!["time".into(), "a".into()], vec![vec![0.0, 1.0], vec![1.0]]).is_err()
        );
        let t = Table::from_columns(vec!["time".into()], vec![vec![]]).unwrap();
        assert!(t.is_empty());
    }
}
