//! The report of an ensemble study: per grid point the probability of each event with its 95 %
//! Wilson interval and the quantiles of each number, read back from the master's
//! `statistics.csv` (and `sensitivity.csv` for Sobol' designs), so that `pinstudy report` on a
//! folder gives the same page as the run that wrote it.

use crate::runner::{description_of, Analysis};
use crate::{io_err, Error, Result};
use master::sweep::StudyOutcome;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A CSV file as a header and rows of strings.
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Csv {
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

    pub fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// A number as the report shows it: 4 significant digits.
fn num(s: &str) -> String {
    match s.parse::<f64>() {
        Ok(x) if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) => format!("{x:.3e}"),
        Ok(x) => format!("{}", (x * 1e4).round() / 1e4),
        Err(_) => s.to_string(),
    }
}

/// Writes `report.md` for an ensemble that ran into `outcome.out_dir`; returns its path.
pub fn write(outcome: &StudyOutcome, analysis: &Analysis, study_file: &Path, _png: bool) -> Result<PathBuf> {
    let dir = &outcome.out_dir;
    let title = analysis.title.clone().unwrap_or_else(|| outcome.study.name.clone());
    let mut md = format!("# {title}\n\n{}\n\n", description_of(study_file));
    let sweep = outcome.study.sweep.as_ref();
    let runs = sweep.map_or(0, |s| s.runs_per_point());
    let _ = writeln!(
        md,
        "{} cases ({} per grid point), {} failed. Intervals are 95 %: Wilson for probabilities, Student t for means.\n",
        outcome.cases.len(),
        runs,
        outcome.failed()
    );
    if let Some(p) = &outcome.statistics {
        let st = Csv::read(p)?;
        md.push_str(&statistics_tables(&st, &sweep.map(|s| s.grid_columns()).unwrap_or_default()));
    }
    if let Some(p) = &outcome.sensitivity {
        let s = Csv::read(p)?;
        md.push_str("## Sobol' indices\n\n| output | parameter | S1 | ST |\n|---|---|---|---|\n");
        let c = |n: &str| s.col(n).ok_or_else(|| Error::Invalid(format!("{}: no column {n}", p.display())));
        let (o, pa, s1, s1c, st, stc) =
            (c("output")?, c("parameter")?, c("S1")?, c("S1_conf")?, c("ST")?, c("ST_conf")?);
        for r in &s.rows {
            let _ = writeln!(
                md,
                "| {} | {} | {} ± {} | {} ± {} |",
                r[o],
                r[pa],
                num(&r[s1]),
                num(&r[s1c]),
                num(&r[st]),
                num(&r[stc])
            );
        }
        md.push('\n');
    }
    let page = dir.join("report.md");
    std::fs::write(&page, md).map_err(io_err(format!("writing {}", page.display())))?;
    Ok(page)
}

/// One table of events and one of numbers per grid point.
fn statistics_tables(st: &Csv, grid: &[String]) -> String {
    let mut md = String::new();
    let idx = |n: &str| st.col(n).unwrap_or(usize::MAX);
    let get = |r: &[String], n: &str| r.get(idx(n)).cloned().unwrap_or_default();
    let mut points: Vec<Vec<String>> = Vec::new();
    for r in &st.rows {
        let g: Vec<String> = grid.iter().map(|c| get(r, c)).collect();
        if !points.contains(&g) {
            points.push(g);
        }
    }
    for g in &points {
        let rows: Vec<&Vec<String>> =
            st.rows.iter().filter(|r| grid.iter().map(|c| get(r, c)).collect::<Vec<_>>() == *g).collect();
        if !grid.is_empty() {
            let label: Vec<String> = grid.iter().zip(g).map(|(c, v)| format!("{c} = {v}")).collect();
            let _ = writeln!(md, "## {}\n", label.join(", "));
        }
        md.push_str("| event | P | 95 % interval | n |\n|---|---|---|---|\n");
        for r in rows.iter().filter(|r| !get(r, "p").is_empty()) {
            let _ = writeln!(
                md,
                "| {} | {} | [{}, {}] | {} |",
                get(r, "output"),
                num(&get(r, "p")),
                num(&get(r, "p_lo")),
                num(&get(r, "p_hi")),
                get(r, "n")
            );
        }
        md.push_str("\n| output | mean | 95 % interval of the mean | p05 | p50 | p95 | n |\n|---|---|---|---|---|---|---|\n");
        for r in rows.iter().filter(|r| get(r, "p").is_empty()) {
            let _ = writeln!(
                md,
                "| {} | {} | [{}, {}] | {} | {} | {} | {} |",
                get(r, "output"),
                num(&get(r, "mean")),
                num(&get(r, "mean_lo")),
                num(&get(r, "mean_hi")),
                num(&get(r, "p05")),
                num(&get(r, "p50")),
                num(&get(r, "p95")),
                get(r, "n")
            );
        }
        md.push('\n');
    }
    md
}
