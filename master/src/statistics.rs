//! Statistics of an ensemble's outcomes, per grid point: for a number its mean with a 95 %
//! Student-t interval, standard deviation and quantiles; for an event (a Boolean outcome per
//! case) its probability with a 95 % Wilson score interval. Written to `statistics.csv`.
//!
//! Conventions (so that numpy/scipy give the same numbers): the standard deviation divides by
//! n - 1; quantiles interpolate linearly between order statistics (numpy's default, Hyndman
//! and Fan's type 7); the Wilson interval has no continuity correction (scipy's
//! `binomtest(k, n).proportion_ci(method="wilson")`).

use crate::error::{Error, Result};
use crate::recorder::format_f64;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use std::path::Path;

/// The confidence level of every interval written.
pub const CONFIDENCE: f64 = 0.95;

/// One case's outcome for one output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// A value output's final value.
    Value(f64),
    /// Whether an event output's event happened.
    Event(bool),
}

/// Descriptive statistics of a numeric outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueStats {
    /// Number of cases.
    pub n: usize,
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1); NaN for n < 2.
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// 5 % quantile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95 % quantile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
    /// Student-t interval of the mean; NaN for n < 2.
    pub mean_lo: f64,
    /// Upper end of the mean's interval.
    pub mean_hi: f64,
}

/// The probability of an event with its Wilson interval.
#[derive(Debug, Clone, PartialEq)]
pub struct EventStats {
    /// Number of cases.
    pub n: usize,
    /// Cases in which the event happened.
    pub hits: usize,
    /// `hits / n`.
    pub p: f64,
    /// Lower end of the Wilson interval of `p`.
    pub p_lo: f64,
    /// Upper end of the Wilson interval.
    pub p_hi: f64,
}

/// Statistics of `xs` (NaN values are left out: a failed case has no outcome).
pub fn value_stats(xs: &[f64]) -> Option<ValueStats> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| !x.is_nan()).collect();
    let n = v.len();
    if n == 0 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / n as f64;
    let (std, half) = if n >= 2 {
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("n >= 2").inverse_cdf(0.5 + CONFIDENCE / 2.0);
        (var.sqrt(), t * var.sqrt() / (n as f64).sqrt())
    } else {
        (f64::NAN, f64::NAN)
    };
    Some(ValueStats {
        n,
        mean,
        std,
        min: v[0],
        p05: quantile(&v, 0.05),
        p50: quantile(&v, 0.5),
        p95: quantile(&v, 0.95),
        max: v[n - 1],
        mean_lo: mean - half,
        mean_hi: mean + half,
    })
}

/// Quantile `q` of sorted data, linear between order statistics (numpy's default).
pub(crate) fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    if lo + 1 >= sorted.len() {
        return sorted[sorted.len() - 1];
    }
    sorted[lo] + frac * (sorted[lo + 1] - sorted[lo])
}

/// `hits` of `n` with the Wilson score interval at [`CONFIDENCE`].
pub fn event_stats(hits: usize, n: usize) -> Option<EventStats> {
    if n == 0 {
        return None;
    }
    let z = z_value();
    let (nf, p) = (n as f64, hits as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    // The bounds touch p exactly at 0 and 1 in exact arithmetic; rounding must not cross it.
    Some(EventStats { n, hits, p, p_lo: (centre - half).clamp(0.0, p), p_hi: (centre + half).clamp(p, 1.0) })
}

/// The two-sided normal quantile of [`CONFIDENCE`] (1.959964 for 95 %).
pub(crate) fn z_value() -> f64 {
    Normal::standard().inverse_cdf(0.5 + CONFIDENCE / 2.0)
}

/// Outcomes gathered per grid point and output, in the order they first arrive.
#[derive(Debug, Clone, Default)]
pub struct Ensemble {
    grid_columns: Vec<String>,
    points: Vec<Point>,
}

#[derive(Debug, Clone)]
struct Point {
    grid: Vec<String>,
    outputs: Vec<(String, Series)>,
}

#[derive(Debug, Clone)]
enum Series {
    Values(Vec<f64>),
    Events { n: usize, hits: usize },
}

/// One line of `statistics.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// The sweep grid's values of this line's point.
    pub grid: Vec<String>,
    /// The output.
    pub output: String,
    /// Its statistics over the point's cases.
    pub stats: Stats,
}

/// The statistics of a value output or of an event output.
#[derive(Debug, Clone, PartialEq)]
pub enum Stats {
    /// Of a value output.
    Value(ValueStats),
    /// Of an event output.
    Event(EventStats),
}

impl Ensemble {
    /// `grid_columns`: the names of the grid's variables (empty for a pure ensemble).
    pub fn new(grid_columns: Vec<String>) -> Ensemble {
        Ensemble { grid_columns, points: Vec::new() }
    }

    /// Adds one outcome of a case at grid point `point` whose grid values are `grid`.
    pub(crate) fn add(&mut self, point: usize, grid: &[String], output: &str, outcome: Outcome) {
        while self.points.len() <= point {
            self.points.push(Point { grid: Vec::new(), outputs: Vec::new() });
        }
        let p = &mut self.points[point];
        if p.grid.is_empty() {
            p.grid = grid.to_vec();
        }
        let k = match p.outputs.iter().position(|(n, _)| n == output) {
            Some(k) => k,
            None => {
                let s = match outcome {
                    Outcome::Value(_) => Series::Values(Vec::new()),
                    Outcome::Event(_) => Series::Events { n: 0, hits: 0 },
                };
                p.outputs.push((output.to_string(), s));
                p.outputs.len() - 1
            }
        };
        match (&mut p.outputs[k].1, outcome) {
            (Series::Values(v), Outcome::Value(x)) => v.push(x),
            (Series::Events { n, hits }, Outcome::Event(b)) => {
                *n += 1;
                *hits += b as usize;
            }
            // A kind that changes between cases (never for one variable): read as a number.
            (Series::Values(v), Outcome::Event(b)) => v.push(f64::from(u8::from(b))),
            (Series::Events { .. }, Outcome::Value(x)) => {
                let e = std::mem::replace(&mut p.outputs[k].1, Series::Values(Vec::new()));
                if let (Series::Events { n, hits }, Series::Values(v)) = (e, &mut p.outputs[k].1) {
                    v.extend((0..n).map(|i| f64::from(u8::from(i < hits))));
                    v.push(x);
                }
            }
        }
    }

    /// The statistics, grid point by grid point, outputs in arrival order.
    pub fn lines(&self) -> Vec<Line> {
        let mut out = Vec::new();
        for p in self.points.iter().filter(|p| !p.outputs.is_empty()) {
            for (name, s) in &p.outputs {
                let stats = match s {
                    Series::Values(v) => value_stats(v).map(Stats::Value),
                    Series::Events { n, hits } => event_stats(*hits, *n).map(Stats::Event),
                };
                if let Some(stats) = stats {
                    out.push(Line { grid: p.grid.clone(), output: name.clone(), stats });
                }
            }
        }
        out
    }

    /// Writes `statistics.csv`: the grid values, `output`, `n`, then the value statistics
    /// (`mean` ... `mean_hi`) or the event's `p`, `p_lo`, `p_hi`; the other group is empty.
    pub(crate) fn write_csv(&self, path: &Path) -> Result<()> {
        let io = |e: csv::Error| {
            Error::io(format!("writing {}", path.display()), std::io::Error::other(e.to_string()))
        };
        let mut w = csv::Writer::from_path(path).map_err(io)?;
        let mut header = self.grid_columns.clone();
        header.extend(
            ["output", "n", "mean", "std", "min", "p05", "p50", "p95", "max", "mean_lo", "mean_hi"]
                .into_iter()
                .chain(["p", "p_lo", "p_hi"])
                .map(String::from),
        );
        w.write_record(&header).map_err(io)?;
        let mut buf = ryu::Buffer::new();
        let mut f = |x: f64| if x.is_nan() { String::new() } else { format_f64(&mut buf, x).to_string() };
        for line in self.lines() {
            let mut row = line.grid.clone();
            row.resize(self.grid_columns.len(), String::new());
            row.push(line.output.clone());
            match &line.stats {
                Stats::Value(s) => {
                    row.push(s.n.to_string());
                    for x in [s.mean, s.std, s.min, s.p05, s.p50, s.p95, s.max, s.mean_lo, s.mean_hi] {
                        row.push(f(x));
                    }
                    row.extend([String::new(), String::new(), String::new()]);
                }
                Stats::Event(e) => {
                    row.push(e.n.to_string());
                    row.extend((0..9).map(|_| String::new()));
                    for x in [e.p, e.p_lo, e.p_hi] {
                        row.push(f(x));
                    }
                }
            }
            w.write_record(&row).map_err(io)?;
        }
        w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        // numpy.quantile(v, [0, .05, .5, .95, 1]) = 1, 1.2, 3, 8.8, 10.
        for (q, want) in [(0.0, 1.0), (0.05, 1.2), (0.5, 3.0), (0.95, 8.8), (1.0, 10.0)] {
            assert!((quantile(&v, q) - want).abs() < 1e-12, "q = {q}");
        }
    }

    #[test]
    fn the_mean_interval_is_students() {
        // n = 2: t(0.975, 1) = 12.706204736174698; mean 1, s = sqrt(2).
        let s = value_stats(&[0.0, 2.0]).unwrap();
        let half = 12.706204736174698 * 2f64.sqrt() / 2f64.sqrt();
        assert!((s.mean_hi - (1.0 + half)).abs() < 1e-9 && (s.mean_lo - (1.0 - half)).abs() < 1e-9);
        assert!(value_stats(&[f64::NAN]).is_none());
        let one = value_stats(&[3.0]).unwrap();
        assert!(one.std.is_nan() && one.mean == 3.0 && one.p50 == 3.0);
    }

    #[test]
    fn wilson_stays_inside_zero_one_and_covers_the_estimate() {
        for (k, n) in [(0, 10), (10, 10), (3, 7), (1, 1000)] {
            let e = event_stats(k, n).unwrap();
            assert!(0.0 <= e.p_lo && e.p_lo <= e.p && e.p <= e.p_hi && e.p_hi <= 1.0, "{k}/{n}");
        }
        // 0 of n: the upper bound is z^2 / (n + z^2).
        let z = z_value();
        let e = event_stats(0, 10).unwrap();
        assert!((e.p_hi - z * z / (10.0 + z * z)).abs() < 1e-12);
    }
}
