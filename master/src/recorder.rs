//! Results as CSV, streamed to disk: `time` first, then one column per recorded variable named
//! `instance.variable`. Readable as is by pandas (`read_csv`) and fmpy (`fmpy.util.read_csv`).
//!
//! Rows are formatted into memory and written to the file whole, at most 64 KiB or 0.2 s of
//! wall time apart and on every exit path, so the file on disk always ends with a complete row:
//! a run that fails leaves a valid file with everything recorded up to the failure, and one
//! that crashes the process loses at most the last 0.2 s.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const FLUSH_BYTES: usize = 64 * 1024;
const FLUSH_INTERVAL: Duration = Duration::from_millis(200);

/// Collects csv's output in memory; `flush` (called only at row ends) writes it to the file.
/// A failed write (a full disk) is cut back to the last whole row, so that the file never
/// ends in a cut number that would read as a wrong value.
pub(crate) struct RowSink {
    file: File,
    pending: Vec<u8>,
    /// Bytes on disk, all of them whole rows.
    written: u64,
}

impl RowSink {
    pub(crate) fn new(file: File) -> RowSink {
        RowSink { file, pending: Vec::with_capacity(FLUSH_BYTES * 2), written: 0 }
    }

    pub(crate) fn sync(&self) -> std::io::Result<()> {
        self.file.sync_data()
    }
}

impl Write for RowSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.pending.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if let Err(e) = self.file.write_all(&self.pending) {
            self.pending.clear();
            let _ = self.file.set_len(self.written);
            let _ = self.file.seek(std::io::SeekFrom::Start(self.written));
            return Err(e);
        }
        self.written += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }
}

pub struct Recorder {
    path: PathBuf,
    csv: csv::Writer<RowSink>,
    last_flush: Instant,
    rows: u64,
    columns: usize,
    /// Positions of the String columns, ascending: their cells are text, quoted where CSV
    /// needs it (a comma, a quote, a line break).
    text_columns: Vec<usize>,
    field: ryu::Buffer,
}

impl Recorder {
    /// Creates (truncates) `path` and writes the header `time,<columns...>`.
    pub fn create(path: &Path, columns: &[String]) -> Result<Recorder> {
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir)
                    .map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
            }
        }
        let file = File::create(path).map_err(|e| Error::io(format!("creating {}", path.display()), e))?;
        let mut r = Recorder {
            path: path.to_path_buf(),
            csv: csv::WriterBuilder::new().has_headers(false).from_writer(RowSink::new(file)),
            last_flush: Instant::now(),
            rows: 0,
            columns: columns.len(),
            text_columns: Vec::new(),
            field: ryu::Buffer::new(),
        };
        let mut header = vec!["time"];
        header.extend(columns.iter().map(String::as_str));
        r.csv.write_record(&header).map_err(|e| r.csv_err(e))?;
        r.flush()?;
        Ok(r)
    }

    fn csv_err(&self, e: csv::Error) -> Error {
        Error::io(format!("writing {}", self.path.display()), std::io::Error::other(e.to_string()))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Columns (positions, ascending) that hold Strings: [`Recorder::row`] writes their text.
    pub fn with_text_columns(mut self, columns: Vec<usize>) -> Recorder {
        self.text_columns = columns;
        self
    }

    /// Appends one row; `values` has one entry per column, `texts` one per text column (in
    /// their order; the numeric value there is ignored).
    pub fn row(&mut self, time: f64, values: &[f64], texts: &[String]) -> Result<()> {
        debug_assert_eq!(values.len(), self.columns);
        debug_assert_eq!(texts.len(), self.text_columns.len());
        let Recorder { csv, field, text_columns, .. } = self;
        let mut res = csv.write_field(format_f64(field, time));
        let mut text = text_columns.iter().zip(texts).peekable();
        for (k, &v) in values.iter().enumerate() {
            if res.is_err() {
                break;
            }
            res = match text.next_if(|(&c, _)| c == k) {
                Some((_, s)) => csv.write_field(s),
                None => csv.write_field(format_f64(field, v)),
            };
        }
        let res = res.and_then(|_| csv.write_record(None::<&[u8]>));
        res.map_err(|e| self.csv_err(e))?;
        self.rows += 1;
        if self.csv.get_ref().pending.len() >= FLUSH_BYTES || self.last_flush.elapsed() >= FLUSH_INTERVAL {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes every complete row formatted so far to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.csv.flush().map_err(|e| Error::io(format!("writing {}", self.path.display()), e))?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Flushes and syncs the file.
    pub fn finish(mut self) -> Result<u64> {
        self.flush()?;
        self.csv.get_ref().sync().map_err(|e| Error::io(format!("syncing {}", self.path.display()), e))?;
        Ok(self.rows)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Whatever path the run took, the rows formatted so far reach the disk.
        let _ = self.flush();
    }
}

/// Shortest text that reads back as the same f64 (`1e-7`, `0.5`, `NaN`, `inf`: all of which
/// numpy and pandas parse). Integers print without a fraction.
pub(crate) fn format_f64(buf: &mut ryu::Buffer, v: f64) -> &str {
    if v.is_finite() {
        let s = buf.format_finite(v);
        s.strip_suffix(".0").unwrap_or(s)
    } else if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
