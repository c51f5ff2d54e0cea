//! `pinstudy compare`: the statistics of two finished ensembles side by side, point by point,
//! each difference with its 95 % interval and a verdict in words.
//!
//! What is compared is each folder's `statistics.csv` (the master's, one row per grid point
//! and output: a probability with its Wilson interval or a mean with its Student-t interval).
//! Points are matched by name: the `point` of an ensemble at `[[sweep.case]]` points, the grid
//! values (`a = 1, b = 2`) of an ensemble over `[sweep.values]`, `all runs` for a pure
//! ensemble. With a baseline, every other point is compared with that one point instead.
//! Nothing is dropped: a point or an output on one side only is listed as such.
//! [`crate::compare_report`] writes the result.

use crate::analysis::Analysis;
use crate::csv_table::Csv;
use crate::difference::{self, Difference, Moments};
use crate::metrics::Options;
use crate::{Error, Result};
use master::statistics::{event_stats, EventStats, Stats, ValueStats};
use std::path::{Path, PathBuf};

/// The name of the one point of an ensemble without a grid.
pub(crate) const WHOLE: &str = "all runs";

/// A point's statistics: each output's name and statistic, in the order of `statistics.csv`.
pub(crate) type Statistics = Vec<(String, Stats)>;

/// One side of a comparison: a study folder's statistics, point by point.
#[derive(Debug, Clone)]
pub struct Ensemble {
    pub(crate) dir: PathBuf,
    /// Each point's name and its statistics, in the order of `statistics.csv`.
    pub(crate) points: Vec<(String, Statistics)>,
    /// The thresholds the metrics were measured with (the study's `[analysis.options]`).
    pub(crate) options: Options,
}

impl Ensemble {
    /// Reads `dir/statistics.csv` (and the options of `dir/study.toml`, if there).
    pub fn read(dir: &Path) -> Result<Ensemble> {
        if !dir.is_dir() {
            return Err(Error::Invalid(format!("{}: no such folder", dir.display())));
        }
        let path = dir.join("statistics.csv");
        if !path.exists() {
            return Err(Error::Invalid(format!(
                "{}: no statistics.csv; compare needs the folder of a finished ensemble (a study with a \
                 random [sweep], after `pinstudy run` or `cosim merge`)",
                dir.display()
            )));
        }
        let st = Csv::read(&path)?;
        let copy = dir.join(master::output::STUDY_COPY);
        let options = if copy.exists() { Analysis::of_file(&copy)?.options } else { Options::default() };
        Ok(Ensemble { dir: dir.to_path_buf(), points: points_of(&st, &path)?, options })
    }

    /// The statistics of the point `name`.
    pub(crate) fn point(&self, name: &str) -> Option<&[(String, Stats)]> {
        self.points.iter().find(|(n, _)| n == name).map(|(_, s)| &s[..])
    }

    /// The names of its points, in file order.
    pub(crate) fn names(&self) -> Vec<&str> {
        self.points.iter().map(|(n, _)| n.as_str()).collect()
    }
}

/// The rows of `statistics.csv` grouped by point (the columns before `output` name it).
fn points_of(st: &Csv, path: &Path) -> Result<Vec<(String, Statistics)>> {
    let col =
        |n: &str| st.col(n).ok_or_else(|| Error::Invalid(format!("{}: no column `{n}`", path.display())));
    let output = col("output")?;
    let grid = &st.header[..output];
    let mut points: Vec<(String, Statistics)> = Vec::new();
    for (k, r) in st.rows.iter().enumerate() {
        let name = point_name(grid, &r[..output]);
        let stats =
            stats_of(st, r).map_err(|e| Error::Invalid(format!("{}:{}: {e}", path.display(), k + 2)))?;
        match points.iter_mut().find(|(n, _)| *n == name) {
            Some((_, s)) => s.push((r[output].clone(), stats)),
            None => points.push((name, vec![(r[output].clone(), stats)])),
        }
    }
    Ok(points)
}

/// A point's name, as reports list it and `compare` matches it: the `point` column's value,
/// grid values as `name = value, ...`, [`WHOLE`] without a grid.
pub(crate) fn point_name(grid: &[String], values: &[String]) -> String {
    match grid {
        [] => WHOLE.to_string(),
        [p] if p == master::cases::POINT => values[0].clone(),
        _ => grid.iter().zip(values).map(|(c, v)| format!("{c} = {v}")).collect::<Vec<_>>().join(", "),
    }
}

/// The names of the points of a study's ensemble as `statistics.csv` will have them (see
/// [`point_name`]), in order; none without a random `[sweep]`.
pub(crate) fn point_names(study: &master::study::Study) -> Vec<String> {
    let Some(s) = study.sweep.as_ref().filter(|s| s.design().is_some()) else { return Vec::new() };
    let (runs, grid) = (s.runs_per_point().max(1), s.grid_columns());
    (0..s.len() / runs).map(|k| point_name(&grid, &s.grid_point(k * runs).1)).collect()
}

/// A row as the master wrote it: an event's probability (`p` set), else a number's statistics.
fn stats_of(st: &Csv, r: &[String]) -> std::result::Result<Stats, String> {
    let get = |n: &str| -> std::result::Result<f64, String> {
        let s = st.col(n).map_or("", |i| r[i].as_str());
        // An empty field is a statistic the master could not give (a std of one run).
        if s.is_empty() {
            return Ok(f64::NAN);
        }
        s.parse().map_err(|_| format!("`{s}` in column `{n}` is not a number"))
    };
    let n = get("n")?;
    if !(n >= 1.0 && n.fract() == 0.0) {
        return Err(format!("n = {n} is not a count of runs"));
    }
    let n = n as usize;
    let p = get("p")?;
    if !p.is_nan() {
        // p is hits / n in its shortest round-trip form: the count comes back exactly.
        return event_stats((p * n as f64).round() as usize, n).map(Stats::Event).ok_or("no runs".into());
    }
    let [mean, std, min, p05, p50, p95, max, mean_lo, mean_hi] =
        ["mean", "std", "min", "p05", "p50", "p95", "max", "mean_lo", "mean_hi"].map(get);
    Ok(Stats::Value(ValueStats {
        n,
        mean: mean?,
        std: std?,
        min: min?,
        p05: p05?,
        p50: p50?,
        p95: p95?,
        max: max?,
        mean_lo: mean_lo?,
        mean_hi: mean_hi?,
    }))
}

/// What the difference B − A says, in words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// The interval of the difference lies above 0.
    Higher,
    /// ... below 0.
    Lower,
    /// It holds 0: this pair of ensembles cannot tell the two apart.
    NotToldApart,
    /// Every run of both sides has the same value.
    Same,
    /// A side has too few runs for an interval (a mean of one run).
    TooFewRuns,
    OnlyInA,
    OnlyInB,
    /// A probability on one side, a mean on the other (the output changed kind).
    KindsDiffer,
}

impl Verdict {
    /// The verdict as the tables write it.
    pub(crate) fn words(self) -> &'static str {
        match self {
            Verdict::Higher => "higher",
            Verdict::Lower => "lower",
            Verdict::NotToldApart => "not told apart",
            Verdict::Same => "the same",
            Verdict::TooFewRuns => "too few runs",
            Verdict::OnlyInA => "only in A",
            Verdict::OnlyInB => "only in B",
            Verdict::KindsDiffer => "not comparable",
        }
    }

    fn of(d: &Difference) -> Verdict {
        if d.lo > 0.0 {
            Verdict::Higher
        } else if d.hi < 0.0 {
            Verdict::Lower
        } else if d.lo == 0.0 && d.hi == 0.0 {
            Verdict::Same
        } else {
            Verdict::NotToldApart
        }
    }
}

/// One output of a pair of points.
#[derive(Debug, Clone)]
pub(crate) struct Row {
    pub(crate) output: String,
    pub(crate) a: Option<Stats>,
    pub(crate) b: Option<Stats>,
    /// B − A with its interval, where both sides have one of the same kind.
    pub(crate) difference: Option<Difference>,
    pub(crate) verdict: Verdict,
}

impl Row {
    fn new(output: &str, a: Option<&Stats>, b: Option<&Stats>) -> Row {
        let difference = match (a, b) {
            (Some(Stats::Event(a)), Some(Stats::Event(b))) => {
                difference::of_proportions(counts(a), counts(b))
            }
            (Some(Stats::Value(a)), Some(Stats::Value(b))) => difference::of_means(moments(a), moments(b)),
            _ => None,
        };
        let verdict = match (a, b, &difference) {
            (_, _, Some(d)) => Verdict::of(d),
            (None, _, _) => Verdict::OnlyInB,
            (_, None, _) => Verdict::OnlyInA,
            (Some(sa), Some(sb), None) if std::mem::discriminant(sa) != std::mem::discriminant(sb) => {
                Verdict::KindsDiffer
            }
            _ => Verdict::TooFewRuns,
        };
        Row { output: output.to_string(), a: a.cloned(), b: b.cloned(), difference, verdict }
    }

    /// Whether this row is a probability (on either side).
    pub(crate) fn is_event(&self) -> bool {
        matches!((&self.a, &self.b), (Some(Stats::Event(_)), _) | (None, Some(Stats::Event(_))))
    }
}

fn counts(e: &EventStats) -> (usize, usize) {
    (e.hits, e.n)
}

fn moments(v: &ValueStats) -> Moments {
    Moments { n: v.n, mean: v.mean, std: v.std }
}

/// Point `b` of side B against point `a` of side A, every output of either.
#[derive(Debug, Clone)]
pub(crate) struct Pair {
    pub(crate) a: String,
    pub(crate) b: String,
    /// A's outputs in its order, then those only B has.
    pub(crate) rows: Vec<Row>,
}

fn pair(a_name: &str, a: &[(String, Stats)], b_name: &str, b: &[(String, Stats)]) -> Pair {
    let find = |s: &'_ [(String, Stats)], o: &str| s.iter().find(|(n, _)| n == o).map(|(_, st)| st.clone());
    let mut rows: Vec<Row> = a.iter().map(|(o, s)| Row::new(o, Some(s), find(b, o).as_ref())).collect();
    rows.extend(b.iter().filter(|(o, _)| find(a, o).is_none()).map(|(o, s)| Row::new(o, None, Some(s))));
    Pair { a: a_name.to_string(), b: b_name.to_string(), rows }
}

/// Two ensembles compared.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub(crate) a: Ensemble,
    pub(crate) b: Ensemble,
    /// The baseline point of A, if every point of B is compared with it.
    pub(crate) baseline: Option<String>,
    pub(crate) pairs: Vec<Pair>,
    /// Points without a match on the other side (by name; none with a baseline).
    pub(crate) only_a: Vec<String>,
    pub(crate) only_b: Vec<String>,
}

impl Comparison {
    /// The points without a match as pairs with an empty other side: every output of such a
    /// point is `only in A` or `only in B` (for compare.csv, which lists everything).
    pub(crate) fn unmatched(&self) -> Vec<Pair> {
        let lone = |e: &Ensemble, n: &String| e.point(n).map(|s| s.to_vec()).unwrap_or_default();
        let a = self.only_a.iter().map(|n| pair(n, &lone(&self.a, n), "", &[]));
        a.chain(self.only_b.iter().map(|n| pair("", &[], n, &lone(&self.b, n)))).collect()
    }
}

/// Each point of `b` against the point of `a` of the same name.
pub fn by_name(a: Ensemble, b: Ensemble) -> Comparison {
    let mut pairs = Vec::new();
    let mut only_a = Vec::new();
    for (name, sa) in &a.points {
        match b.point(name) {
            Some(sb) => pairs.push(pair(name, sa, name, sb)),
            None => only_a.push(name.clone()),
        }
    }
    let only_b = b.names().into_iter().filter(|n| a.point(n).is_none()).map(String::from).collect();
    Comparison { a, b, baseline: None, pairs, only_a, only_b }
}

/// Each point of `b` against the point `baseline` of `a` (the baseline itself left out when `a`
/// and `b` are one folder).
pub fn against_baseline(a: Ensemble, b: Ensemble, baseline: &str) -> Result<Comparison> {
    let base = a
        .point(baseline)
        .ok_or_else(|| {
            Error::Invalid(format!(
                "{}: no point `{baseline}` (its points: {})",
                a.dir.display(),
                a.names().join(", ")
            ))
        })?
        .to_vec();
    let same_folder = a.dir == b.dir;
    let pairs: Vec<Pair> = b
        .points
        .iter()
        .filter(|(n, _)| !(same_folder && n == baseline))
        .map(|(n, s)| pair(baseline, &base, n, s))
        .collect();
    if pairs.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no point besides the baseline `{baseline}` to compare with it",
            b.dir.display()
        )));
    }
    Ok(Comparison { a, b, baseline: Some(baseline.to_string()), pairs, only_a: vec![], only_b: vec![] })
}
