//! The report of an ensemble study: per grid point the probability of each event with its 95 %
//! Wilson interval and the quantiles of each number, read back from the master's
//! `statistics.csv` (and `sensitivity.csv` for Sobol' designs), so that `pinstudy report` on a
//! folder gives the same page as the run that wrote it.

use crate::analysis::{description_of, setup_for, Analysis};
use crate::compare;
use crate::ensemble_plots::{self as ep, DivergenceCurve};
use crate::metrics::{self, Options};
use crate::plots::Figure;
use crate::report::relative_link;
use crate::report_text::{definitions_of, num};
use crate::{io_err, Error, Result};
use master::sweep::StudyOutcome;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use crate::csv_table::Csv;

/// Writes `report.md` for an ensemble that ran into `outcome.out_dir`; returns its path.
pub fn write(outcome: &StudyOutcome, analysis: &Analysis, study_file: &Path, png: bool) -> Result<PathBuf> {
    let dir = &outcome.out_dir;
    let title = analysis.title.clone().unwrap_or_else(|| outcome.study.name.clone());
    let notes = description_of(study_file);
    let mut md = format!("# {title}\n\n{}", crate::introduction::introduction(&outcome.study, &notes));
    // The warning `run` printed, where the reader of the figures sees it.
    if let Ok(mds) = outcome.study.model_descriptions() {
        for w in crate::analysis::fine_perturbations(&outcome.study, &mds, &analysis.layout) {
            let _ = writeln!(md, "> **Warning:** {w}\n");
        }
    }
    let sweep = outcome.study.sweep.as_ref();
    let runs = sweep.map_or(0, |s| s.runs_per_point());
    let _ = writeln!(
        md,
        "{} cases ({} per grid point), {} failed. Intervals are 95 %: Wilson for probabilities, Student t for means.\n",
        outcome.ran,
        runs,
        outcome.failed()
    );
    if let Some(p) = &outcome.statistics {
        let st = Csv::read(p)?;
        let grid = sweep.map(|s| s.grid_columns()).unwrap_or_default();
        md.push_str(&summary(&st, &grid));
        md.push_str(&definitions(&st, &analysis.options));
        if let Some(b) = &analysis.baseline {
            md.push_str(&baseline_section(dir, b, study_file)?);
        }
        md.push_str(&statistics_tables(&st, &grid));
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
    md.push_str(&plots_section(outcome, analysis, png)?);
    let page = dir.join("report.md");
    std::fs::write(&page, md).map_err(io_err(format!("writing {}", page.display())))?;
    Ok(page)
}

/// Every point of the ensemble in `dir` against its `baseline` point (`[analysis] baseline` of
/// `study_file`, which an unknown point is refused at), as `pinstudy compare DIR --baseline`.
fn baseline_section(dir: &Path, baseline: &str, study_file: &Path) -> Result<String> {
    let ensemble = compare::Ensemble::read(dir)?;
    let names: Vec<String> = ensemble.names().into_iter().map(String::from).collect();
    crate::analysis::check_baseline(study_file, baseline, &names)?;
    let c = compare::against_baseline(ensemble.clone(), ensemble, baseline)?;
    Ok(crate::compare_report::section(&c))
}

/// "## Definitions": a line per output of `statistics.csv`, in its order, each `metric:` output's
/// from [`crate::metrics::DEFINITIONS`], one line for all `final:` outputs.
fn definitions(st: &Csv, opts: &Options) -> String {
    let Some(out) = st.col("output") else { return String::new() };
    definitions_of(st.rows.iter().map(|r| r[out].as_str()), opts)
}

/// The events a reader of a rotor ensemble asks about first, with how to say them.
const KEY_EVENTS: [(&str, &str); 8] = [
    ("metric:passed_resonance", "the rotor passes the resonance and stays above it to the end (sustained)"),
    ("metric:reached_resonance", "the rotor reaches the passage speed at some time (it may fall back)"),
    ("metric:captured", "the run ends below the resonance"),
    ("metric:wall_contact_while_pins_in", "the disc touches the wall while the pins are in"),
    ("metric:wall_contact_before_pins_in", "the disc touches the wall before the pins are in"),
    ("metric:wall_contact", "the disc touches the wall at all (before the pins are in, too)"),
    ("metric:full_rub", "the disc falls into full annular rub"),
    ("metric:backward_whirl", "the disc ends in backward whirl"),
];

/// In words: per key event, its probability at each grid point, and which points differ by
/// more than the sampling uncertainty (disjoint 95 % intervals) and which cannot be told apart.
fn summary(st: &Csv, grid: &[String]) -> String {
    let col = |n: &str| st.col(n);
    let (Some(out), Some(p), Some(lo), Some(hi)) = (col("output"), col("p"), col("p_lo"), col("p_hi")) else {
        return String::new();
    };
    let label = |r: &[String]| -> String {
        let g: Vec<String> = grid.iter().filter_map(|c| col(c).map(|k| r[k].clone())).collect();
        if grid.len() == 1 && grid[0] == "point" {
            g.join(", ")
        } else {
            grid.iter().zip(&g).map(|(c, v)| format!("{c} = {v}")).collect::<Vec<_>>().join(", ")
        }
    };
    let mut md = String::from(
        "## Summary

",
    );
    let mut any = false;
    for (name, words) in KEY_EVENTS {
        let rows: Vec<&Vec<String>> = st.rows.iter().filter(|r| r[out] == name && !r[p].is_empty()).collect();
        if rows.is_empty() {
            continue;
        }
        any = true;
        let at: Vec<String> = rows
            .iter()
            .map(|r| {
                let pct = |s: &str| s.parse::<f64>().map_or(s.to_string(), |x| format!("{:.0} %", 100.0 * x));
                let where_ = if grid.is_empty() { String::new() } else { format!(" at {}", label(r)) };
                format!("{}{where_} [{}, {}]", pct(&r[p]), pct(&r[lo]), pct(&r[hi]))
            })
            .collect();
        let _ = write!(md, "- P({words}): {}.", at.join("; "));
        let iv: Vec<(f64, f64)> =
            rows.iter().map(|r| (r[lo].parse().unwrap_or(0.0), r[hi].parse().unwrap_or(1.0))).collect();
        let mut apart = Vec::new();
        let mut alike = Vec::new();
        for i in 0..rows.len() {
            for j in i + 1..rows.len() {
                let pair = format!("{} and {}", label(rows[i]), label(rows[j]));
                if iv[i].1 < iv[j].0 || iv[j].1 < iv[i].0 {
                    apart.push(pair);
                } else {
                    alike.push(pair);
                }
            }
        }
        if rows.len() > 1 && rows.len() <= 6 {
            if !apart.is_empty() {
                let _ = write!(
                    md,
                    " Differs by more than the sampling uncertainty between {}.",
                    apart.join("; ")
                );
            }
            if !alike.is_empty() {
                let _ = write!(md, " Not told apart by this ensemble: {}.", alike.join("; "));
            }
        }
        md.push('\n');
    }
    if !any {
        return String::new();
    }
    md.push_str(
        "\nA probability here is over starts that differ by up to the perturbation the study draws: it says how \
         often an outcome happens for this model and these parameters, not which outcome one real run will have. \
         Points that differ only in a model choice (a contact law, a damping) show what the answer depends on.\n\n",
    );
    md
}

/// A cell of a statistics table: a column as it is, a column through [`num`], or an interval
/// `[lo, hi]` of two columns through [`num`].
enum Cell {
    Text(&'static str),
    Num(&'static str),
    Interval(&'static str, &'static str),
}

/// The tables of a grid point: whether it lists the events (rows with a `p`) or the numbers,
/// its heading, its cells.
const STATISTICS_TABLES: [(bool, &str, &[Cell]); 2] = [
    (
        true,
        "| event | P | 95 % interval | n |\n|---|---|---|---|\n",
        &[Cell::Text("output"), Cell::Num("p"), Cell::Interval("p_lo", "p_hi"), Cell::Text("n")],
    ),
    (
        false,
        "\n| output | mean | 95 % interval of the mean | p05 | p50 | p95 | n |\n|---|---|---|---|---|---|---|\n",
        &[
            Cell::Text("output"),
            Cell::Num("mean"),
            Cell::Interval("mean_lo", "mean_hi"),
            Cell::Num("p05"),
            Cell::Num("p50"),
            Cell::Num("p95"),
            Cell::Text("n"),
        ],
    ),
];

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
        for (events, head, cells) in STATISTICS_TABLES {
            md.push_str(head);
            for r in rows.iter().filter(|r| get(r, "p").is_empty() != events) {
                let cells: Vec<String> = cells
                    .iter()
                    .map(|c| match *c {
                        Cell::Text(n) => get(r, n),
                        Cell::Num(n) => num(&get(r, n)),
                        Cell::Interval(lo, hi) => format!("[{}, {}]", num(&get(r, lo)), num(&get(r, hi))),
                    })
                    .collect();
                let _ = writeln!(md, "| {} |", cells.join(" | "));
            }
        }
        md.push('\n');
    }
    md
}

/// What each kind of plot shows, under its heading.
const HOW_PROBABILITY: &str = "How to read: each dot is an event's estimated probability at a grid point, the \
shaded band (a bar, for named points) its 95 % Wilson interval; where the intervals of two points do not overlap, \
the difference is more than sampling noise.";
const HOW_FOREST: &str =
    "How to read: each dot is an event's estimated probability over all cases, the bar its 95 % \
Wilson interval (the numbers on the right: estimate [interval], cases).";
const HOW_ECDF: &str =
    "How to read: a curve at x is the fraction of a grid point's cases whose value is at most x; \
the median is where it crosses 0.5, a vertical step is a value many cases share, and a curve to the right of \
another has larger values throughout.";
const HOW_CONVERGENCE: &str = "How to read: the estimate p(n) from the first n cases in case order, with its 95 % \
Wilson band; the ensemble is large enough when the curve has settled and the band (which narrows like 1/sqrt(n)) \
is as narrow as the question needs.";
const HOW_SOBOL: &str = "How to read: S1 is the share of the output's variance that a parameter causes alone, ST \
the share it takes part in, interactions included; ST well above S1 means interactions, ST near 0 a parameter \
that does not matter. Error bars: the 95 % bootstrap interval (±conf); with few samples they are wide and an index \
can fall outside [0, 1].";
const HOW_DIVERGENCE: &str = "How to read: the distance between the disc centres of two runs that differ only in the \
initial value shown, on a log scale: a straight rise is exponential growth of the difference (chaos), its slope \
the growth rate; the curve levels off at the size of the orbit, where the two runs are no longer related.";

/// The `## Plots` section: every plot of the ensemble, each kind under its heading with a line
/// on how to read it. The plots go to `DIR/plots/`.
fn plots_section(outcome: &StudyOutcome, analysis: &Analysis, png: bool) -> Result<String> {
    let dir = &outcome.out_dir;
    let plots = dir.join("plots");
    let grid = outcome.study.sweep.as_ref().map(|s| s.grid_columns()).unwrap_or_default();
    let mut kinds: Vec<(String, &str, Vec<Figure>)> = Vec::new();
    let (events, values, constant) = match &outcome.statistics {
        Some(p) => {
            let st = Csv::read(p)?;
            let (e, v) = ep::outputs_of(&st);
            (e, v, ep::constant_outputs(&st))
        }
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    if let Some(p) = &outcome.statistics {
        let figs = ep::probability_vs(p, &plots)?;
        let pure = figs.len() == 1 && figs[0].path.ends_with("probabilities.svg");
        let heading =
            if pure { "Probabilities".to_string() } else { "Probability against a parameter".to_string() };
        kinds.push((heading, if pure { HOW_FOREST } else { HOW_PROBABILITY }, figs));
    }
    if let Some(t) = &outcome.table {
        let metrics: Vec<String> = values.iter().filter(|v| v.starts_with("metric:")).cloned().collect();
        let metrics: Vec<String> =
            metrics.into_iter().filter(|m| !constant.iter().any(|(c, _)| c == m)).collect();
        kinds.push(("Distributions".into(), HOW_ECDF, ep::ecdf(t, &grid, &metrics, &plots)?));
        let key = ep::key_events(&events);
        kinds.push(("Convergence".into(), HOW_CONVERGENCE, ep::convergence(t, &grid, &key, &plots)?));
    }
    if let Some(p) = &outcome.sensitivity {
        let wanted = ep::sobol_outputs(&events, &values);
        kinds.push(("Sobol' indices".into(), HOW_SOBOL, ep::sobol_bars(p, &wanted, &plots)?));
    }
    // The ensemble's report stands even if the two runs cannot be compared: a note instead.
    let mut divergence_text = None;
    if let Some(d) = &analysis.divergence {
        let (a, b) = ep::divergence_files(dir);
        if a.exists() && b.exists() {
            let path = plots.join("divergence.svg");
            let limit = outcome.study.model_descriptions().ok().and_then(|mds| {
                let base = master::study::Case { name: "base".into(), values: Vec::new() };
                setup_for(&outcome.study, &mds, &base, &analysis.layout).ok().map(|s| 2.0 * s.gap())
            });
            let caption = format!("distance between two runs whose {} differs by {:e}", d.variable, d.delta);
            let figs = match ep::divergence(&a, &b, &analysis.layout, d, limit, &path) {
                Ok(curve) => {
                    divergence_text = Some(divergence_note(&curve, d.delta, limit));
                    vec![Figure { caption, path }]
                }
                Err(e) => {
                    divergence_text = Some(format!("The divergence plot could not be drawn: {e}."));
                    Vec::new()
                }
            };
            kinds.push(("Sensitivity to the initial state".into(), HOW_DIVERGENCE, figs));
        }
    }
    let shown = |(h, _, f): &&(String, &str, Vec<Figure>)| !f.is_empty() || h.starts_with("Sensitivity");
    let mut md = String::new();
    if !kinds.iter().any(|k| shown(&k)) {
        return Ok(md);
    }
    md.push_str("## Plots\n\n");
    for (heading, how, figs) in kinds.iter().filter(shown) {
        if png {
            crate::plots::to_png(figs)?;
        }
        let _ = writeln!(md, "### {heading}\n\n{how}\n");
        for f in figs {
            let _ = writeln!(md, "![{}]({})\n", f.caption, relative_link(&f.path, dir));
        }
        let same: Vec<String> = constant
            .iter()
            .filter(|(c, _)| c.starts_with("metric:"))
            .map(|(c, v)| format!("{} = {}", ep::pretty(c), num(v)))
            .collect();
        if heading == "Distributions" && !same.is_empty() {
            let _ = writeln!(md, "Not drawn, the same in every case: {}.\n", same.join(", "));
        }
        if let Some(t) = divergence_text.as_ref().filter(|_| heading.starts_with("Sensitivity")) {
            let _ = writeln!(md, "{t}\n");
        }
    }
    Ok(md)
}

/// The numbers under the divergence plot: when the distance passes a few levels.
fn divergence_note(c: &DivergenceCurve, delta: f64, limit: Option<f64>) -> String {
    let mut parts =
        vec![format!("initial distance {:.3e} m", c.distance.first().copied().unwrap_or(f64::NAN))];
    let mut levels =
        vec![(1e3 * delta.abs(), format!("{:.0e} m", 1e3 * delta.abs())), (1e-6, "1 µm".to_string())];
    if let Some(l) = limit {
        levels.push((0.1 * l, format!("0.1 · 2 r0 = {:.3} mm", 0.1 * l * 1e3)));
    }
    for (level, name) in levels {
        match c.first_above(level) {
            Some(t) => parts.push(format!("above {name} from t = {t:.3} s")),
            None => parts.push(format!("never above {name}")),
        }
    }
    parts.push(format!("largest {:.3} mm", c.max() * 1e3));
    format!("Distance: {}.", parts.join("; "))
}

/// "# Convergence in the communication step": a row per point, metric and step of `rows`
/// (`master::converge`), the value and the difference to the finest step with their 95 %
/// intervals and the verdict, then the metrics' definitions. Only the `metric:` outputs when
/// there are any (the `final:` ones are in convergence.csv).
pub(crate) fn convergence_section(rows: &[master::converge::Row], opts: &Options) -> String {
    let n = master::converge::number;
    let shown: Vec<&master::converge::Row> = if rows.iter().any(|r| r.output.starts_with("metric:")) {
        rows.iter().filter(|r| r.output.starts_with("metric:")).collect()
    } else {
        rows.iter().collect()
    };
    let g = |x: f64| if x.is_finite() { format!("{x:.4}") } else { "–".into() };
    let mut md = String::from(
        "# Convergence in the communication step\n\nEach statistic at each step against the finest \
         step's (`convergence.csv`; master/src/converge.rs): the difference carries both 95 % \
         intervals, sqrt(hw² + hw²); *converged* when that interval holds 0 or the difference is \
         within the tolerance.\n\n| point | output | step [s] | value [95 %] | difference to the finest [95 %] | verdict |\n|---|---|---|---|---|---|\n",
    );
    for r in &shown {
        let e = &r.estimate;
        let value =
            if e.lo == e.hi { g(e.value) } else { format!("{} [{}, {}]", g(e.value), g(e.lo), g(e.hi)) };
        let diff = if r.verdict == "reference" {
            "–".to_string()
        } else if r.diff_lo == r.diff_hi {
            g(r.diff)
        } else {
            format!("{} [{}, {}]", g(r.diff), g(r.diff_lo), g(r.diff_hi))
        };
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {value} | {diff} | {} |",
            r.point,
            r.output,
            n(r.step),
            r.verdict
        );
    }
    let mut keys: Vec<&str> = Vec::new();
    for r in &shown {
        if let Some(k) = r.output.strip_prefix("metric:") {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    if !keys.is_empty() {
        md.push_str("\n## Definitions\n\n");
        md.push_str(&metrics::definitions_table(keys.iter().map(|k| (format!("`metric:{k}`"), *k)), opts));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::convergence_section;
    use crate::metrics::Options;
    use master::converge::{Estimate, Row};

    fn row(output: &str, step: f64, p: f64, verdict: &'static str) -> Row {
        let estimate = Estimate { statistic: "p", value: p, lo: p - 0.05, hi: p + 0.05 };
        Row {
            point: "a".into(),
            output: output.into(),
            step,
            estimate,
            diff: p - 0.2,
            diff_lo: p - 0.27,
            diff_hi: p - 0.13,
            verdict,
            order: None,
        }
    }

    /// The metrics' rows only (the `final:` ones stay in the CSV), each with its verdict, and the
    /// definition of every metric shown.
    #[test]
    fn the_convergence_table_shows_the_metrics_and_defines_them() {
        let rows = [
            row("metric:captured", 0.004, 0.4, "not converged"),
            row("metric:captured", 0.001, 0.2, "reference"),
            row("final:rotor.x", 0.004, 0.0, "converged"),
        ];
        let md = convergence_section(&rows, &Options::default());
        assert!(md.contains("| a | `metric:captured` | 0.004 | 0.4000 [0.3500, 0.4500] | 0.2000 [0.1300, 0.2700] | not converged |"), "{md}");
        assert!(
            md.contains("| a | `metric:captured` | 0.001 | 0.2000 [0.1500, 0.2500] | – | reference |"),
            "{md}"
        );
        assert!(!md.contains("final:rotor.x"));
        assert!(md.contains("| `metric:captured` | the run ends below the resonance"), "{md}");
    }
}
