//! The page and the table of a [`Comparison`]: `compare.md` (Markdown: a summary in words, a
//! table of probabilities and one of means per pair of points, the definitions) and
//! `compare.csv` (every output, `final:` ones included, in full precision).

use crate::compare::{Comparison, Pair, Row, Verdict};
use crate::ensemble_plots::pretty;
use crate::io_err;
use crate::report_text::{definitions_of, num};
use crate::Result;
use master::converge::number;
use master::statistics::Stats;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How to read the tables, under the page's title.
const HOW: &str = "Each row gives, on each side, a probability with its 95 % Wilson interval or a mean \
with its 95 % Student-t interval, and the number of runs n it is over; then the difference B − A with its \
95 % interval: Newcombe's hybrid score interval for two probabilities, Welch's for two means. Verdict: \
*higher* or *lower* when the interval of the difference lies above or below 0, *not told apart* when it \
holds 0, *the same* when every run of both sides has one value. The intervals take the two sides as \
independent; grid points of one study share their random draws, which makes them conservative there.";

/// A statistic's value, interval and n: `value`, `lo`, `hi`, `n`.
fn parts(s: &Stats) -> (f64, f64, f64, usize) {
    match s {
        Stats::Event(e) => (e.p, e.p_lo, e.p_hi, e.n),
        Stats::Value(v) => (v.mean, v.mean_lo, v.mean_hi, v.n),
    }
}

fn show(x: f64) -> String {
    if x.is_finite() {
        num(&x.to_string())
    } else {
        "–".into()
    }
}

fn with_interval(value: f64, lo: f64, hi: f64) -> String {
    if lo.is_finite() && hi.is_finite() {
        format!("{} [{}, {}]", show(value), show(lo), show(hi))
    } else {
        show(value)
    }
}

/// The cells of one side: the value with its interval, and n.
fn side_cells(s: &Option<Stats>) -> [String; 2] {
    match s {
        Some(s) => {
            let (v, lo, hi, n) = parts(s);
            [with_interval(v, lo, hi), n.to_string()]
        }
        None => ["–".into(), "–".into()],
    }
}

/// The outputs a page shows: the rotor metrics when there are any (the `final:` values are in
/// compare.csv), else all.
fn shown(c: &Comparison) -> impl Fn(&Row) -> bool {
    let metrics = c.pairs.iter().flat_map(|p| &p.rows).any(|r| r.output.starts_with("metric:"));
    move |r: &Row| !metrics || r.output.starts_with("metric:")
}

/// `compare.md`.
pub fn markdown(c: &Comparison) -> String {
    let mut md = match &c.baseline {
        Some(b) => format!("# Comparison with the baseline point `{b}`\n\n"),
        None => "# Comparison of two ensembles\n\n".to_string(),
    };
    let base = c.baseline.as_ref().map_or(String::new(), |b| format!(", its point `{b}`"));
    let _ = writeln!(md, "- A: `{}`{base}\n- B: `{}`\n", c.a.dir.display(), c.b.dir.display());
    md.push_str(&body(c, "##", "compare.csv (`--csv`)"));
    let keep = shown(c);
    let outputs = c.pairs.iter().flat_map(|p| &p.rows).filter(|r| keep(r)).map(|r| r.output.as_str());
    md.push_str(&definitions_of(outputs, &c.a.options));
    md
}

/// The section of an ensemble's report that compares every point with its baseline (`[analysis]
/// baseline`): the tables of [`markdown`] a level down, without the definitions the report has.
pub(crate) fn section(c: &Comparison) -> String {
    let b = c.baseline.as_deref().unwrap_or_default();
    let mut md = format!("## Comparison with the baseline point `{b}`\n\n");
    let _ = writeln!(
        md,
        "A is the baseline `{b}`, B each other point (`pinstudy compare DIR --baseline {b}`).\n"
    );
    let csv = format!("`pinstudy compare DIR --baseline {b} --csv`");
    md.push_str(&body(c, "###", &csv));
    md
}

/// How to read, the summary and each pair's tables, under headings of `level` (`##`); `csv`
/// says where the rows not shown are.
fn body(c: &Comparison, level: &str, csv: &str) -> String {
    let keep = shown(c);
    let mut md = format!("{HOW}\n\n");
    if c.a.options != c.b.options {
        md.push_str(
            "> **Note:** A and B measured their metrics with different thresholds (`[analysis.options]` \
             of their study.toml); the definitions below are A's.\n\n",
        );
    }
    md.push_str(&unmatched(c));
    let _ = writeln!(md, "{level} Summary\n");
    for p in &c.pairs {
        let _ = writeln!(md, "- {}: {}", pair_name(c, p), summary(p, &keep));
    }
    md.push('\n');
    for p in &c.pairs {
        md.push_str(&pair_tables(c, p, &keep, level));
    }
    let hidden = c.pairs.iter().flat_map(|p| &p.rows).filter(|r| !keep(r)).count();
    if hidden > 0 {
        let _ = writeln!(md, "The {hidden} rows of `final:` values are in {csv}.\n");
    }
    md
}

/// The points with no match on the other side, by name.
fn unmatched(c: &Comparison) -> String {
    let list = |v: &[String]| v.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    let mut md = String::new();
    if !c.only_a.is_empty() {
        let _ = writeln!(md, "Points only in A (not compared): {}.\n", list(&c.only_a));
    }
    if !c.only_b.is_empty() {
        let _ = writeln!(md, "Points only in B (not compared): {}.\n", list(&c.only_b));
    }
    if c.pairs.is_empty() {
        md.push_str("No point is in both: nothing to compare.\n\n");
    }
    md
}

fn pair_name(c: &Comparison, p: &Pair) -> String {
    if c.baseline.is_none() && p.a == p.b {
        format!("`{}`", p.a)
    } else {
        format!("`{}` against `{}`", p.b, p.a)
    }
}

/// The statistic as the summary names it: `P(x)` or `mean x`.
fn statistic(r: &Row) -> String {
    if r.is_event() {
        format!("P({})", pretty(&r.output))
    } else {
        format!("mean {}", pretty(&r.output))
    }
}

/// One line: the statistics told apart by name, the others counted by verdict.
fn summary(p: &Pair, keep: &impl Fn(&Row) -> bool) -> String {
    let rows: Vec<&Row> = p.rows.iter().filter(|r| keep(r)).collect();
    let named = |v: Verdict| {
        let names: Vec<String> = rows.iter().filter(|r| r.verdict == v).map(|r| statistic(r)).collect();
        (!names.is_empty()).then(|| format!("{} in B: {}", v.words(), names.join(", ")))
    };
    let mut parts: Vec<String> = [Verdict::Higher, Verdict::Lower].into_iter().filter_map(named).collect();
    for v in [Verdict::NotToldApart, Verdict::Same, Verdict::TooFewRuns, Verdict::KindsDiffer] {
        let n = rows.iter().filter(|r| r.verdict == v).count();
        if n > 0 {
            parts.push(format!("{n} {}", v.words()));
        }
    }
    for v in [Verdict::OnlyInA, Verdict::OnlyInB] {
        let names: Vec<String> = rows.iter().filter(|r| r.verdict == v).map(|r| statistic(r)).collect();
        if !names.is_empty() {
            parts.push(format!("{}: {}", v.words(), names.join(", ")));
        }
    }
    parts.join("; ") + "."
}

/// The pair's table of probabilities, then its table of means, under a heading of `level`.
fn pair_tables(c: &Comparison, p: &Pair, keep: &impl Fn(&Row) -> bool, level: &str) -> String {
    let mut md = format!("{level} {}\n\n", pair_name(c, p));
    for (events, head) in [(true, "event | P"), (false, "output | mean")] {
        let rows: Vec<&Row> = p.rows.iter().filter(|r| keep(r) && r.is_event() == events).collect();
        if rows.is_empty() {
            continue;
        }
        let (what, stat) = head.split_once(" | ").expect("two words");
        let _ = writeln!(
            md,
            "| {what} | A: {stat} [95 %] | n | B: {stat} [95 %] | n | B − A [95 %] | verdict |\n|---|---|---|---|---|---|---|"
        );
        for r in rows {
            let [a, na] = side_cells(&r.a);
            let [b, nb] = side_cells(&r.b);
            let d = r.difference.map_or("–".into(), |d| with_interval(d.value, d.lo, d.hi));
            let _ =
                writeln!(md, "| `{}` | {a} | {na} | {b} | {nb} | {d} | {} |", r.output, r.verdict.words());
        }
        md.push('\n');
    }
    md
}

/// `compare.csv`: a line per pair of points and output, then per output of each unmatched point
/// (the other side's point empty); numbers in their shortest round-trip form, empty where a
/// side or an interval is missing.
pub fn csv(c: &Comparison) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let head = [
        "point_a",
        "point_b",
        "output",
        "statistic",
        "a",
        "a_lo",
        "a_hi",
        "a_n",
        "b",
        "b_lo",
        "b_hi",
        "b_n",
        "diff",
        "diff_lo",
        "diff_hi",
        "verdict",
    ];
    w.write_record(head).expect("in memory");
    let f = |x: f64| if x.is_finite() { number(x) } else { String::new() };
    for p in c.pairs.iter().chain(&c.unmatched()) {
        for r in &p.rows {
            let mut rec = vec![p.a.clone(), p.b.clone(), r.output.clone()];
            rec.push(if r.is_event() { "p" } else { "mean" }.to_string());
            for s in [&r.a, &r.b] {
                match s {
                    Some(s) => {
                        let (v, lo, hi, n) = parts(s);
                        rec.extend([f(v), f(lo), f(hi), n.to_string()]);
                    }
                    None => rec.extend((0..4).map(|_| String::new())),
                }
            }
            match r.difference {
                Some(d) => rec.extend([f(d.value), f(d.lo), f(d.hi)]),
                None => rec.extend((0..3).map(|_| String::new())),
            }
            rec.push(r.verdict.words().to_string());
            w.write_record(&rec).expect("in memory");
        }
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("CSV of UTF-8 fields")
}

/// Writes `out/compare.md` and `out/compare.csv` (creating `out`, replacing those two files,
/// nothing else); returns their paths.
pub fn write(c: &Comparison, out: &Path) -> Result<[PathBuf; 2]> {
    std::fs::create_dir_all(out).map_err(io_err(format!("creating {}", out.display())))?;
    let (md, table) = (out.join("compare.md"), out.join("compare.csv"));
    std::fs::write(&md, markdown(c)).map_err(io_err(format!("writing {}", md.display())))?;
    std::fs::write(&table, csv(c)).map_err(io_err(format!("writing {}", table.display())))?;
    Ok([md, table])
}
