//! `sweep.csv`, one row per case in case order, and what is computed from its rows: the
//! ensemble's `statistics.csv` and a Sobol' design's `sensitivity.csv`.
//!
//! A row is a pure function of its case, and the statistics are computed from the rows' text
//! (numbers in their shortest round-trip form, events as `true`/`false`), so a run, a resumed
//! run and a merge of shards write the same bytes.

use crate::cases::{cell, Sweep, POINT};
use crate::error::{Error, Result};
use crate::output::{part_path, publish};
use crate::recorder::{format_f64, RowSink};
use crate::sampling::Design;
use crate::sensitivity;
use crate::statistics::{Ensemble, Outcome};
use crate::study::Case;
use crate::system::{RunReport, RunStatus};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The columns before the case's values.
pub const FIXED: [&str; 5] = ["case", "name", "status", "end_time", "steps"];

/// The columns of a sweep's table.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub values: Vec<String>,
    /// `final:<instance.variable>` and a post-processor's `metric:<name>`.
    pub outcomes: Vec<String>,
}

impl Header {
    pub fn row(&self) -> Vec<String> {
        let mut h: Vec<String> = FIXED.iter().map(|s| s.to_string()).collect();
        h.extend(self.values.iter().cloned());
        h.extend(self.outcomes.iter().cloned());
        h.push("error".into());
        h
    }

    /// The cells of the value columns of `case`, as its row holds them.
    fn value_cells<'a>(&'a self, case: &'a Case) -> impl Iterator<Item = String> + 'a {
        self.values.iter().map(move |vc| {
            if vc == POINT {
                // Cases of an ensemble at named points are called `<point>,sample=<run>`.
                case.name.split_once(",sample=").map_or(case.name.clone(), |(p, _)| p.to_string())
            } else {
                case.values
                    .iter()
                    .find(|a| &a.name.value == vc)
                    .map_or(String::new(), |a| cell(&a.value.value))
            }
        })
    }

    /// Why `row` is not a row of case `index` as the study makes it now (its name or one of
    /// its values differ: an edited row, or one from another study or seed), if it is not.
    pub fn mismatch(&self, row: &[String], index: usize, case: &Case) -> Option<String> {
        if row.first().map(String::as_str) != Some(index.to_string().as_str()) {
            return Some(format!("its index is not {index}"));
        }
        if row.get(1) != Some(&case.name) {
            return Some(format!(
                "its name is {:?}, the study's case {index} is {:?}",
                row.get(1),
                case.name
            ));
        }
        let cells = row.iter().skip(FIXED.len());
        for ((column, have), want) in self.values.iter().zip(cells).zip(self.value_cells(case)) {
            if *have != want {
                return Some(format!("its {column} is {have}, the study's is {want}"));
            }
        }
        None
    }

    /// The row of case `index`.
    pub fn format(
        &self,
        index: usize,
        case: &Case,
        report: &RunReport,
        outcomes: &[(String, Outcome)],
    ) -> Vec<String> {
        let mut buf = ryu::Buffer::new();
        let mut row = vec![
            index.to_string(),
            case.name.clone(),
            report.status.label().to_string(),
            format_f64(&mut buf, report.end_time).to_string(),
            report.steps.to_string(),
        ];
        row.extend(self.value_cells(case));
        for oc in &self.outcomes {
            row.push(match outcomes.iter().find(|(n, _)| n == oc).map(|(_, o)| *o) {
                Some(Outcome::Value(v)) => format_f64(&mut buf, v).to_string(),
                Some(Outcome::Event(b)) => b.to_string(),
                None => String::new(),
            });
        }
        row.push(match &report.status {
            RunStatus::Failed(e) => e.to_string().replace('\n', " | "),
            s @ RunStatus::Crashed { .. } => s.crash_text().unwrap_or_default().replace('\n', " | "),
            _ => String::new(),
        });
        row
    }

    /// A row for a case that did not run to its end (interrupted before it started or in flight).
    pub fn interrupted(&self, index: usize, case: &Case) -> Vec<String> {
        let mut row =
            vec![index.to_string(), case.name.clone(), "interrupted".into(), String::new(), "0".into()];
        row.resize(self.row().len(), String::new());
        row
    }
}

/// An outcome read back from its cell.
pub fn parse_outcome(cell: &str) -> Option<Outcome> {
    match cell {
        "" => None,
        "true" => Some(Outcome::Event(true)),
        "false" => Some(Outcome::Event(false)),
        x => x.parse().ok().map(Outcome::Value),
    }
}

/// Whether a row's status is a result of the case (completed or terminated by an FMU).
pub fn counts(status: &str) -> bool {
    matches!(status, "completed" | "terminated")
}

/// Whether a row's status will not change if the case is run again.
pub fn is_final(status: &str) -> bool {
    matches!(status, "completed" | "terminated" | "failed" | "crashed")
}

/// A table file written row by row, flushed whole rows at a time, under its `.part` name
/// until [`TableWriter::finish`].
pub struct TableWriter {
    path: PathBuf,
    w: csv::Writer<RowSink>,
}

impl TableWriter {
    pub fn create(path: &Path, header: &[String]) -> Result<TableWriter> {
        let part = part_path(path);
        let file =
            std::fs::File::create(&part).map_err(|e| Error::io(format!("creating {}", part.display()), e))?;
        let mut t = TableWriter {
            path: path.to_path_buf(),
            w: csv::WriterBuilder::new().from_writer(RowSink::new(file)),
        };
        t.row(header)?;
        Ok(t)
    }

    pub fn row(&mut self, row: &[String]) -> Result<()> {
        let part = part_path(&self.path);
        let io = |e: std::io::Error| Error::io(format!("writing {}", part.display()), e);
        self.w.write_record(row).map_err(|e| io(std::io::Error::other(e.to_string())))?;
        // Whole rows on disk as cases end: an interrupted or killed sweep keeps its finished rows.
        self.w.flush().map_err(io)
    }

    pub fn finish(mut self) -> Result<PathBuf> {
        self.w.flush().map_err(|e| Error::io(format!("writing {}", self.path.display()), e))?;
        self.w.get_ref().sync().map_err(|e| Error::io(format!("syncing {}", self.path.display()), e))?;
        publish(&self.path)?;
        Ok(self.path)
    }
}

/// A table as text: its header and its rows.
pub type TableText = (Vec<String>, Vec<Vec<String>>);

/// A table's header and rows, from its final file or, when a killed run left only that, its
/// `.part` file (whose rows are whole).
pub fn read_table(path: &Path) -> Result<Option<TableText>> {
    let file = if path.exists() { path.to_path_buf() } else { part_path(path) };
    if !file.exists() {
        return Ok(None);
    }
    let bad = |e: csv::Error| Error::Usage(format!("{}: {e}", file.display()));
    let mut bytes = std::fs::read(&file).map_err(|e| Error::io(format!("reading {}", file.display()), e))?;
    // A run killed while writing leaves a last line without its end: not a row (its case runs
    // again), not an error.
    if !bytes.is_empty() && !bytes.ends_with(b"\n") {
        let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        log::warn!("{}: its last line is cut short; that case runs again", file.display());
        bytes.truncate(whole);
    }
    let mut rd = csv::ReaderBuilder::new().flexible(false).from_reader(&bytes[..]);
    let header = rd.headers().map_err(bad)?.iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| r.map(|r| r.iter().map(String::from).collect()))
        .collect::<std::result::Result<Vec<Vec<String>>, _>>()
        .map_err(bad)?;
    Ok(Some((header, rows)))
}

/// The statistics and Sobol' indices of the rows added so far, in case order.
pub struct Aggregates<'a> {
    sweep: &'a Sweep,
    header: Header,
    ensemble: Option<Ensemble>,
    /// Sobol' designs: per grid point and output, the value of every run in run order.
    sobol: Option<Vec<Outputs>>,
}

/// One grid point's outputs of a Sobol' design, each with its value per run (NaN: no value).
type Outputs = BTreeMap<String, Vec<f64>>;

impl<'a> Aggregates<'a> {
    /// `whole`: the rows will be every case of the sweep (not one shard's), which Sobol'
    /// indices need.
    pub fn new(sweep: &'a Sweep, header: Header, whole: bool) -> Aggregates<'a> {
        let random = sweep.design().is_some();
        Aggregates {
            sweep,
            header,
            ensemble: random.then(|| Ensemble::new(sweep.grid_columns())),
            sobol: (sweep.design() == Some(Design::Sobol) && whole).then(Vec::new),
        }
    }

    /// Adds case `index`'s row (as written in the table).
    pub fn add(&mut self, index: usize, row: &[String]) {
        if self.ensemble.is_none() || !counts(&row[2]) {
            return;
        }
        let (point, grid) = self.sweep.grid_point(index);
        let first = FIXED.len() + self.header.values.len();
        let cells = self.header.outcomes.iter().zip(&row[first..]);
        if let Some(e) = self.ensemble.as_mut() {
            for (name, cell) in cells.clone() {
                if let Some(o) = parse_outcome(cell) {
                    e.add(point, &grid, name, o);
                }
            }
        }
        if let Some(ys) = self.sobol.as_mut() {
            if ys.len() <= point {
                ys.resize_with(point + 1, BTreeMap::new);
            }
            let run = index % self.sweep.runs_per_point();
            for (name, cell) in cells {
                let y = ys[point].entry(name.clone()).or_default();
                y.resize(run, f64::NAN);
                y.push(match parse_outcome(cell) {
                    Some(Outcome::Value(v)) => v,
                    Some(Outcome::Event(b)) => f64::from(u8::from(b)),
                    None => f64::NAN,
                });
            }
        }
    }

    /// Writes `statistics<suffix>.csv` (ensembles) and `sensitivity.csv` (whole Sobol' designs)
    /// into `dir`; returns their paths.
    pub fn write(self, dir: &Path, suffix: &str) -> Result<(Option<PathBuf>, Option<PathBuf>)> {
        let statistics = match &self.ensemble {
            Some(e) => {
                let p = dir.join(format!("statistics{suffix}.csv"));
                e.write_csv(&part_path(&p))?;
                publish(&p)?;
                Some(p)
            }
            None => None,
        };
        let sensitivity = match &self.sobol {
            Some(ys) => {
                let p = dir.join("sensitivity.csv");
                write_sensitivity(&part_path(&p), self.sweep, ys)?;
                publish(&p)?;
                Some(p)
            }
            None => None,
        };
        Ok((statistics, sensitivity))
    }
}

/// `sensitivity.csv`: grid values, output, parameter, S1, S1_conf, ST, ST_conf.
fn write_sensitivity(path: &Path, sweep: &Sweep, ys: &[Outputs]) -> Result<()> {
    let io = |e: csv::Error| {
        Error::io(format!("writing {}", path.display()), std::io::Error::other(e.to_string()))
    };
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    let mut header = sweep.grid_columns();
    header.extend(["output", "parameter", "S1", "S1_conf", "ST", "ST_conf"].map(String::from));
    w.write_record(&header).map_err(io)?;
    let k = sweep.random().len();
    let runs = sweep.runs_per_point();
    let mut buf = ryu::Buffer::new();
    for (point, outputs) in ys.iter().enumerate() {
        let (_, grid) = sweep.grid_point(point * runs);
        for (name, y) in outputs {
            let mut y = y.clone();
            y.resize(runs, f64::NAN);
            let Some(idx) = sensitivity::sobol_indices(&y, k, sweep.seed()) else {
                // Said, not left as a table with only its header.
                let missing = y.iter().filter(|v| !v.is_finite()).count();
                let why = if missing > 0 {
                    format!("{missing} of its {runs} runs have no value (failed cases): Sobol' indices need every run")
                } else {
                    "it has the same value in every run".to_string()
                };
                let at = if grid.is_empty() { String::new() } else { format!(" at {}", grid.join(", ")) };
                log::warn!("sensitivity.csv: no Sobol' indices of {name}{at}: {why}");
                continue;
            };
            for (v, i) in sweep.random().iter().zip(idx) {
                let mut row = grid.clone();
                row.extend([name.clone(), v.name.value.clone()]);
                for x in [i.s1, i.s1_conf, i.st, i.st_conf] {
                    row.push(format_f64(&mut buf, x).to_string());
                }
                w.write_record(&row).map_err(io)?;
            }
        }
    }
    w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))
}
