//! `cosim converge`: one study run at several communication steps with the same cases, and every
//! statistic it gives compared with the finest step's, in `convergence.csv`.
//!
//! Each step runs as a study of its own into `OUT/step-H/` (a complete output folder: resumable,
//! mergeable). What is compared, per grid point (or case) and output:
//! * an ensemble's `statistics.csv`: the mean of a number with its 95 % interval, the
//!   probability of an event with its Wilson interval;
//! * a sweep without an ensemble (`sweep.csv`) or a single run (`results.csv`): every recorded
//!   variable's final value, exactly.
//!
//! The difference to the finest step carries the intervals of both, combined as
//! sqrt(hw_a² + hw_b²) (the runs are not independent, so this is conservative). A statistic is
//! *converged* at a step when that interval holds 0, or when |diff| <= atol + rtol |finest|.
//! For exact values the observed order of the error at step h_i is
//! ln(|v_i − v_{i+1}| / |v_{i+1} − v_{i+2}|) / ln(h_i / h_{i+1}) (Richardson: the steps in
//! decreasing order; exact for a constant ratio).

use crate::error::{Error, Result};
use crate::output::write_atomic;
use crate::recorder::format_f64;
use crate::study::{Study, MAX_STEPS};
use crate::sweep::{run_study, StudyOptions, StudyOutcome};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The flags of `cosim converge` and `pinstudy converge` (flattened into both).
#[derive(Debug, Clone, clap::Args)]
pub struct ConvergeArgs {
    /// The communication steps, comma-separated (e.g. 4e-3,2e-3,1e-3); at least two.
    #[arg(long, value_delimiter = ',', required = true)]
    pub steps: Vec<f64>,
    /// A statistic is also converged when |diff| <= atol + rtol |finest| (exact values have
    /// no interval).
    #[arg(long, default_value_t = 1e-3)]
    pub rtol: f64,
    /// The absolute part of that tolerance.
    #[arg(long, default_value_t = 0.0)]
    pub atol: f64,
}

impl ConvergeArgs {
    /// The tolerance the arguments give.
    pub fn tolerance(&self) -> Tolerance {
        Tolerance { rtol: self.rtol, atol: self.atol }
    }
}

/// What counts as converged without intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance of the difference to the finest step.
    pub rtol: f64,
    /// Absolute tolerance of that difference.
    pub atol: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance { rtol: 1e-3, atol: 0.0 }
    }
}

/// One statistic of one step's run.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// `mean`, `p` (probability) or `final` (an exact value).
    pub statistic: &'static str,
    /// The estimate.
    pub value: f64,
    /// Its 95 % interval (`value` twice for an exact value).
    pub lo: f64,
    /// Upper end of the 95 % interval.
    pub hi: f64,
}

impl Estimate {
    fn half_width(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }
}

/// A row of `convergence.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The ensemble point (or the study, when it has none).
    pub point: String,
    /// The output.
    pub output: String,
    /// The communication step of this run.
    pub step: f64,
    /// The statistic at this step.
    pub estimate: Estimate,
    /// Difference to the finest step's estimate, with its interval.
    pub diff: f64,
    /// Lower end of the difference's interval.
    pub diff_lo: f64,
    /// Upper end of the difference's interval.
    pub diff_hi: f64,
    /// `reference` (the finest step), `converged`, `not converged` or `n/a` (not finite).
    pub verdict: &'static str,
    /// Observed order at this step (exact values, from this step and the next two).
    pub order: Option<f64>,
}

/// The steps run and the comparison.
pub struct Converged {
    /// The folder of the whole comparison.
    pub out_dir: PathBuf,
    /// Each step's run, in decreasing step order.
    pub runs: Vec<(f64, StudyOutcome)>,
    /// One row per point, output and step.
    pub rows: Vec<Row>,
    /// `convergence.csv`.
    pub table: PathBuf,
}

/// The shortest text that reads back as `x`.
pub fn number(x: f64) -> String {
    format_f64(&mut ryu::Buffer::new(), x).to_string()
}

/// The folder of step `h` inside `out`: `step-H` with H as the shortest round-trip decimal.
pub(crate) fn step_dir(out: &Path, h: f64) -> PathBuf {
    out.join(format!("step-{}", number(h)))
}

/// Runs `study` at each of `steps` (at least two, distinct, each a valid communication step of
/// the run) into `opts.out` (or the study's output folder), and writes `convergence.csv` there.
pub fn converge(study: &Study, steps: &[f64], opts: &StudyOptions, tol: Tolerance) -> Result<Converged> {
    let steps = checked_steps(study, steps)?;
    let out = opts.out.clone().unwrap_or_else(|| study.output_dir.clone());
    std::fs::create_dir_all(&out).map_err(|e| Error::io(format!("creating {}", out.display()), e))?;
    let mut runs = Vec::new();
    let mut estimates = Vec::new();
    for &h in &steps {
        let mut s = study.clone();
        s.experiment.step = h;
        // The folder's own study copy and manifest must say which step ran.
        s.text = format!("{}\n# run by `cosim converge` at experiment.step = {}\n", s.text, number(h));
        let o = StudyOptions { out: Some(step_dir(&out, h)), ..opts.clone() };
        log::info!("converge: experiment.step = {} -> {}", number(h), step_dir(&out, h).display());
        let outcome = run_study(&s, &o)?;
        if outcome.failed() > 0 || outcome.interrupted > 0 {
            return Err(Error::Usage(format!(
                "converge: at experiment.step = {}, {} case(s) failed and {} were interrupted ({}): \
                 statistics of a partial run are not compared",
                number(h),
                outcome.failed(),
                outcome.interrupted,
                outcome.out_dir.display()
            )));
        }
        estimates.push(read_estimates(&outcome)?);
        runs.push((h, outcome));
    }
    let rows = compare(&steps, &estimates, tol);
    let table = out.join("convergence.csv");
    write_atomic(&table, table_text(&rows).as_bytes())?;
    Ok(Converged { out_dir: out, runs, rows, table })
}

/// The steps in decreasing order, each checked like `experiment.step`.
fn checked_steps(study: &Study, steps: &[f64]) -> Result<Vec<f64>> {
    let ex = &study.experiment;
    let mut v = steps.to_vec();
    for &h in &v {
        let count = (ex.stop - ex.start) / h;
        if !(h.is_finite() && h > 0.0) || h > ex.stop - ex.start || count.ceil() > MAX_STEPS as f64 {
            return Err(Error::Usage(format!(
                "--steps: {h} is not a communication step of a run from {} to {} (positive, at most the run, \
                 at most {MAX_STEPS:e} steps)",
                ex.start, ex.stop
            )));
        }
    }
    v.sort_by(|a, b| b.total_cmp(a));
    v.dedup();
    if v.len() < 2 {
        return Err(Error::Usage("--steps: give at least two different steps".into()));
    }
    Ok(v)
}

type Estimates = BTreeMap<(String, String), Estimate>;

/// One step's estimates by (point, output).
fn read_estimates(o: &StudyOutcome) -> Result<Estimates> {
    if let Some(p) = &o.statistics {
        return from_statistics(p);
    }
    if let Some(p) = &o.table {
        return from_sweep(p);
    }
    from_results(&o.out_dir.join("results.csv"))
}

fn reader(path: &Path) -> Result<csv::Reader<std::fs::File>> {
    csv::Reader::from_path(path).map_err(|e| Error::Usage(format!("{}: {e}", path.display())))
}

fn bad(path: &Path) -> impl Fn(csv::Error) -> Error + '_ {
    move |e| Error::Usage(format!("{}: {e}", path.display()))
}

/// A number of a table, NaN for an empty field.
fn num(s: &str) -> f64 {
    s.parse().unwrap_or(f64::NAN)
}

fn from_statistics(path: &Path) -> Result<Estimates> {
    let mut rd = reader(path)?;
    let head = rd.headers().map_err(bad(path))?.clone();
    let col = |n: &str| {
        head.iter()
            .position(|h| h == n)
            .ok_or_else(|| Error::Usage(format!("{}: no column {n}", path.display())))
    };
    let [point, output, mean, lo, hi, p, p_lo, p_hi] =
        ["point", "output", "mean", "mean_lo", "mean_hi", "p", "p_lo", "p_hi"].map(col);
    let (point, output, mean, lo, hi, p, p_lo, p_hi) = (point?, output?, mean?, lo?, hi?, p?, p_lo?, p_hi?);
    let mut out = Estimates::new();
    for r in rd.records() {
        let r = r.map_err(bad(path))?;
        let e = if r[p].is_empty() {
            Estimate { statistic: "mean", value: num(&r[mean]), lo: num(&r[lo]), hi: num(&r[hi]) }
        } else {
            Estimate { statistic: "p", value: num(&r[p]), lo: num(&r[p_lo]), hi: num(&r[p_hi]) }
        };
        out.insert((r[point].to_string(), r[output].to_string()), e);
    }
    Ok(out)
}

fn exact(v: f64) -> Estimate {
    Estimate { statistic: "final", value: v, lo: v, hi: v }
}

/// A sweep without an ensemble: each case's `final:` columns, the case's name as its point.
fn from_sweep(path: &Path) -> Result<Estimates> {
    let mut rd = reader(path)?;
    let head = rd.headers().map_err(bad(path))?.clone();
    let name = head.iter().position(|h| h == "name");
    let finals: Vec<(usize, &str)> =
        head.iter().enumerate().filter(|(_, h)| h.starts_with("final:")).collect();
    let mut out = Estimates::new();
    for (k, r) in rd.records().enumerate() {
        let r = r.map_err(bad(path))?;
        let point = name.map_or_else(|| format!("case {k}"), |i| r[i].to_string());
        for &(i, h) in &finals {
            out.insert((point.clone(), h.to_string()), exact(num(&r[i])));
        }
    }
    Ok(out)
}

/// A single run: the last row of `results.csv`, each column but time as `final:NAME`.
fn from_results(path: &Path) -> Result<Estimates> {
    let mut rd = reader(path)?;
    let head = rd.headers().map_err(bad(path))?.clone();
    let last = rd.records().last().ok_or_else(|| Error::Usage(format!("{}: no rows", path.display())))?;
    let last = last.map_err(bad(path))?;
    Ok(head
        .iter()
        .zip(last.iter())
        .skip(1)
        .map(|(h, v)| (("base".to_string(), format!("final:{h}")), exact(num(v))))
        .collect())
}

/// The rows of `convergence.csv`: every (point, output) of the finest step, at every step
/// (`steps` in decreasing order, `est` in the same order).
fn compare(steps: &[f64], est: &[Estimates], tol: Tolerance) -> Vec<Row> {
    let finest = est.last().expect("at least two steps");
    let mut rows = Vec::new();
    for (key, f) in finest {
        let series: Vec<Option<&Estimate>> = est.iter().map(|e| e.get(key)).collect();
        for (i, (&h, e)) in steps.iter().zip(&series).enumerate() {
            let Some(e) = e else { continue };
            let diff = e.value - f.value;
            let hw = e.half_width().hypot(f.half_width());
            let (diff_lo, diff_hi) = if hw.is_finite() { (diff - hw, diff + hw) } else { (diff, diff) };
            let verdict = if i + 1 == steps.len() {
                "reference"
            } else if !diff.is_finite() {
                "n/a"
            } else if (diff_lo <= 0.0 && 0.0 <= diff_hi) || diff.abs() <= tol.atol + tol.rtol * f.value.abs()
            {
                "converged"
            } else {
                "not converged"
            };
            let order = (e.statistic == "final" && i + 2 < steps.len())
                .then(|| Some((series[i + 1]?.value, series[i + 2]?.value)))
                .flatten()
                .and_then(|(v1, v2)| {
                    let (d0, d1) = ((e.value - v1).abs(), (v1 - v2).abs());
                    let p = (d0 / d1).ln() / (h / steps[i + 1]).ln();
                    (d0 > 0.0 && d1 > 0.0 && p.is_finite()).then_some(p)
                });
            rows.push(Row {
                point: key.0.clone(),
                output: key.1.clone(),
                step: h,
                estimate: (*e).clone(),
                diff,
                diff_lo,
                diff_hi,
                verdict,
                order,
            });
        }
    }
    rows
}

fn table_text(rows: &[Row]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let head = [
        "point",
        "output",
        "statistic",
        "step",
        "value",
        "lo",
        "hi",
        "diff",
        "diff_lo",
        "diff_hi",
        "verdict",
        "order",
    ];
    w.write_record(head).expect("in memory");
    for r in rows {
        let f = |x: f64| if x.is_finite() { number(x) } else { String::new() };
        w.write_record([
            r.point.clone(),
            r.output.clone(),
            r.estimate.statistic.to_string(),
            f(r.step),
            f(r.estimate.value),
            f(r.estimate.lo),
            f(r.estimate.hi),
            f(r.diff),
            f(r.diff_lo),
            f(r.diff_hi),
            r.verdict.to_string(),
            r.order.map_or(String::new(), f),
        ])
        .expect("in memory");
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("CSV of UTF-8 fields")
}

/// One line per step: how many of its statistics are converged.
pub fn summary(rows: &[Row]) -> Vec<String> {
    let mut by: BTreeMap<u64, (f64, usize, usize)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.verdict != "reference") {
        let e = by.entry(r.step.to_bits()).or_insert((r.step, 0, 0));
        e.2 += 1;
        if r.verdict == "converged" {
            e.1 += 1;
        }
    }
    let mut lines: Vec<(f64, String)> = by
        .into_values()
        .map(|(h, ok, n)| (h, format!("step {}: {ok} of {n} statistics converged", number(h))))
        .collect();
    lines.sort_by(|a, b| b.0.total_cmp(&a.0));
    lines.into_iter().map(|l| l.1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(v: f64, hw: f64) -> Estimate {
        Estimate { statistic: if hw > 0.0 { "mean" } else { "final" }, value: v, lo: v - hw, hi: v + hw }
    }

    /// v(h) = 1 + 3 h^2: order 2 at every step with two finer ones; the verdict from the
    /// tolerance; intervals that overlap the finest's are converged.
    #[test]
    fn order_and_verdicts() {
        let steps = [0.4, 0.2, 0.1, 0.05];
        let exact: Vec<Estimates> = steps
            .iter()
            .map(|h| Estimates::from([(("base".into(), "final:x".into()), est(1.0 + 3.0 * h * h, 0.0))]))
            .collect();
        let rows = compare(&steps, &exact, Tolerance { rtol: 0.05, atol: 0.0 });
        assert_eq!(rows.len(), 4);
        for r in &rows[..2] {
            assert!((r.order.unwrap() - 2.0).abs() < 1e-9, "{r:?}");
        }
        assert!(rows[2].order.is_none() && rows[3].order.is_none());
        // diff at 0.1: 3 (0.01 - 0.0025) = 0.0225 < 0.05 x 1.0075; at 0.2 it is 0.1125.
        let verdicts: Vec<&str> = rows.iter().map(|r| r.verdict).collect();
        assert_eq!(verdicts, ["not converged", "not converged", "converged", "reference"]);

        let ens = vec![
            Estimates::from([(("a".into(), "metric:x".into()), est(0.30, 0.05))]),
            Estimates::from([(("a".into(), "metric:x".into()), est(0.15, 0.05))]),
            Estimates::from([(("a".into(), "metric:x".into()), est(0.20, 0.05))]),
        ];
        let rows = compare(&[4.0, 2.0, 1.0], &ens, Tolerance { rtol: 0.0, atol: 0.0 });
        // |diff| 0.1, then 0.05, against the combined half-width 0.0707.
        assert_eq!(
            rows.iter().map(|r| r.verdict).collect::<Vec<_>>(),
            ["not converged", "converged", "reference"]
        );
        assert!((rows[0].diff_hi - (0.1 + 0.05 * 2f64.sqrt())).abs() < 1e-12);
    }
}
