//! `pinstudy compare` as a user runs it (issue 30): two small ensembles of the closed loop,
//! compared by point name into a folder and against a baseline on stdout; and each report's
//! introduction lists the study's own points, not those its header comment names. The FMUs
//! come from `cargo xtask pack` (target/fmu, or the folder FMU_DIR names).

mod common;

use common::{ensemble_study as study, ok, pinstudy};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file under `dir` with its size and modification time.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, std::time::SystemTime)> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let m = e.metadata().unwrap();
        if m.is_dir() {
            out.extend(snapshot(&e.path()));
        } else {
            out.insert(e.path(), (m.len(), m.modified().unwrap()));
        }
    }
    out
}

/// The lines of a CSV as maps from column to field.
fn rows(text: &str) -> Vec<BTreeMap<String, String>> {
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines.map(|l| head.iter().map(|h| h.to_string()).zip(l.split(',').map(String::from)).collect()).collect()
}

fn f(r: &BTreeMap<String, String>, c: &str) -> f64 {
    r[c].parse().unwrap_or_else(|_| panic!("{c} = `{}` in {r:?}", r[c]))
}

/// A statistic of `statistics.csv`: (point, output) -> (value, n).
fn statistics(dir: &Path) -> BTreeMap<(String, String), (f64, String)> {
    let text = std::fs::read_to_string(dir.join("statistics.csv")).unwrap();
    rows(&text)
        .into_iter()
        .map(|r| {
            let v = if r["p"].is_empty() { f(&r, "mean") } else { f(&r, "p") };
            ((r["point"].clone(), r["output"].clone()), (v, r["n"].clone()))
        })
        .collect()
}

#[test]
fn two_ensembles_compared_by_point_and_against_a_baseline() {
    let d = tempfile::tempdir().unwrap();
    let a_study = study(d.path(), "a", 6, 1, &[("slow", 100.0), ("fast", 400.0)]);
    let b_study = study(d.path(), "b", 8, 2, &[("fast", 400.0), ("faster", 700.0)]);
    let (a, b, out) = (d.path().join("A"), d.path().join("B"), d.path().join("cmp"));
    ok(&[&"run", &a_study, &"--out", &a]);
    ok(&[&"run", &b_study, &"--out", &b]);

    // (b) The introduction lists the study's points with their values; the comment's
    // "stick-pins" is the author's note only.
    let report = std::fs::read_to_string(b.join("report.md")).unwrap();
    let intro = &report[..report.find("### Author's notes").expect("author's notes")];
    assert!(intro.contains("Points (2):"), "{intro}");
    assert!(intro.contains("| `fast` | `pins.pulse_rate` = 400, `pins.start_rate` = 400 |"), "{intro}");
    assert!(intro.contains("| `faster` | `pins.pulse_rate` = 700"), "{intro}");
    assert!(!intro.contains("slow") && !intro.contains("stick-pins"), "{intro}");
    assert!(intro
        .contains("Each point runs 8 times (Monte Carlo design, seed 2), drawing `rotor.theta0` uniform"));

    // (a) By name, into a folder: compare.md and compare.csv there and nothing else anywhere.
    let (before_a, before_b) = (snapshot(&a), snapshot(&b));
    let printed = ok(&[&"compare", &a, &b, &"--out", &out]);
    assert_eq!(printed.lines().count(), 2, "{printed}");
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    names.sort();
    assert_eq!(names, ["compare.csv", "compare.md"]);
    assert_eq!((snapshot(&a), snapshot(&b)), (before_a, before_b));
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("Points only in A (not compared): `slow`."), "{md}");
    assert!(md.contains("Points only in B (not compared): `faster`."), "{md}");
    assert!(md.contains("## `fast`\n"), "{md}");
    assert!(md.contains("| event | A: P [95 %] | n | B: P [95 %] | n | B − A [95 %] | verdict |"));
    assert!(md.contains("| `metric:captured` | the run ends below the resonance"), "definitions: {md}");

    // Each row's sides are the folders' statistics, its difference B − A inside its interval,
    // its verdict the interval's sign.
    let table = rows(&std::fs::read_to_string(out.join("compare.csv")).unwrap());
    let (sa, sb) = (statistics(&a), statistics(&b));
    let fast: Vec<_> = table.iter().filter(|r| r["point_a"] == "fast" && r["point_b"] == "fast").collect();
    assert_eq!(
        fast.len(),
        sa.keys().filter(|k| k.0 == "fast").count().max(sb.keys().filter(|k| k.0 == "fast").count())
    );
    for r in &fast {
        let key = ("fast".to_string(), r["output"].clone());
        if r["verdict"].starts_with("only in") {
            assert!(sa.contains_key(&key) != sb.contains_key(&key), "{r:?}");
            continue;
        }
        assert_eq!((f(r, "a"), r["a_n"].clone()), sa[&key], "{r:?}");
        assert_eq!((f(r, "b"), r["b_n"].clone()), sb[&key], "{r:?}");
        assert_eq!((r["a_n"].as_str(), r["b_n"].as_str()), ("6", "8"));
        if r["diff"].is_empty() {
            continue;
        }
        let (diff, lo, hi) = (f(r, "diff"), f(r, "diff_lo"), f(r, "diff_hi"));
        assert!((diff - (f(r, "b") - f(r, "a"))).abs() <= 1e-12 * (1.0 + diff.abs()), "{r:?}");
        assert!(lo <= diff && diff <= hi, "{r:?}");
        let want = if lo > 0.0 {
            "higher"
        } else if hi < 0.0 {
            "lower"
        } else if lo == 0.0 && hi == 0.0 {
            "the same"
        } else {
            "not told apart"
        };
        assert_eq!(r["verdict"], want, "{r:?}");
    }
    let lone = |p: &str, side: &str| {
        table.iter().filter(|r| r[side] == p && r["verdict"].starts_with("only in")).count()
    };
    assert_eq!(lone("slow", "point_a"), sa.keys().filter(|k| k.0 == "slow").count());
    assert_eq!(lone("faster", "point_b"), sb.keys().filter(|k| k.0 == "faster").count());

    // Against a baseline of one folder, on stdout: every other point, no file written.
    let before = snapshot(d.path());
    let md = ok(&[&"compare", &a, &"--baseline", &"slow"]);
    assert_eq!(snapshot(d.path()), before);
    assert!(md.starts_with("# Comparison with the baseline point `slow`"), "{md}");
    assert!(md.contains("## `fast` against `slow`"), "{md}");
    assert!(!md.contains("## `slow` against"), "{md}");
    // A folder against itself: every difference is exactly 0 and nothing is told apart.
    let same = rows(&ok(&[&"compare", &a, &a, &"--csv"]));
    assert!(!same.is_empty());
    assert!(same.iter().all(|r| r["diff"].is_empty() || f(r, "diff") == 0.0), "{same:?}");
    assert!(same.iter().all(|r| r["verdict"] == "not told apart" || r["verdict"] == "the same"), "{same:?}");
}

#[test]
fn bad_folders_and_points_are_named() {
    let d = tempfile::tempdir().unwrap();
    let o = pinstudy(&[&"compare", &d.path(), &d.path().join("nowhere")]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}: no statistics.csv", d.path().display())), "{err}");
    let a = d.path().join("A");
    ok(&[&"run", &study(d.path(), "a", 2, 1, &[("slow", 100.0)]), &"--out", &a]);
    let o = pinstudy(&[&"compare", &a, &"--baseline", &"fast"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no point `fast` (its points: slow)"), "{err}");
    let o = pinstudy(&[&"compare", &a, &"--baseline", &"slow"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no point besides the baseline `slow`"), "{err}");
    let o = pinstudy(&[&"compare", &a]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--baseline POINT"));
}

/// The tables of `## HEADING` in a compare page: from that line to the next section, or to the
/// note on the `final:` rows.
fn pair_section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md.find(&format!("## {heading}\n")).unwrap_or_else(|| panic!("no `## {heading}` in {md}"));
    let rest = &md[start + 3..];
    let end = [rest.find("\n## "), rest.find("\nThe ")].into_iter().flatten().min().unwrap_or(rest.len());
    &md[start..start + 3 + end]
}

/// `[analysis] baseline = "POINT"` (issue 30): the ensemble's report holds the comparison of
/// every other point with the baseline, the very tables `pinstudy compare DIR --baseline POINT`
/// prints; a point the study does not have is refused before anything runs, and by `report`,
/// naming the file and line, with exit code 2.
#[test]
fn a_baseline_in_the_study_puts_the_comparison_in_its_report() {
    let d = tempfile::tempdir().unwrap();
    let path = study(d.path(), "a", 4, 1, &[("slow", 100.0), ("fast", 400.0), ("faster", 700.0)]);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{text}[analysis]\nbaseline = \"slow\"\n")).unwrap();
    let a = d.path().join("A");
    ok(&[&"run", &path, &"--out", &a]);
    let report = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(report.contains("## Comparison with the baseline point `slow`\n"), "{report}");
    let printed = ok(&[&"compare", &a, &"--baseline", &"slow"]);
    for pair in ["`fast` against `slow`", "`faster` against `slow`"] {
        let table = pair_section(&printed, pair);
        assert!(
            table.contains("| event | A: P [95 %] | n | B: P [95 %] | n | B − A [95 %] | verdict |"),
            "{table}"
        );
        assert!(table.contains("| `metric:captured` |"), "{table}");
        let down = table.replacen("## ", "### ", 1);
        assert!(report.contains(&down), "no\n{down}\nin\n{report}");
    }
    assert!(report.contains("- `fast` against `slow`: "), "the summary: {report}");
    assert!(!report.contains("`slow` against `slow`"), "{report}");
    // `pinstudy report` writes the same page.
    std::fs::remove_file(a.join("report.md")).unwrap();
    ok(&[&"report", &a]);
    assert_eq!(std::fs::read_to_string(a.join("report.md")).unwrap(), report);

    // An unknown point: refused before any case runs, at its line.
    let line = text.lines().count() + 2;
    std::fs::write(&path, format!("{text}[analysis]\nbaseline = \"medium\"\n")).unwrap();
    let b = d.path().join("B");
    let o = pinstudy(&[&"run", &path, &"--out", &b]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let want = format!(
        "{}:{line}:12: [analysis] baseline: no point `medium` (the study's points: `slow`, `fast`, `faster`)",
        path.display()
    );
    assert!(err.contains(&want), "{err}\nwanted {want}");
    assert!(!b.exists(), "nothing ran");
    // ... and in a folder's copy of the study, by `pinstudy report`.
    let copy = a.join("study.toml");
    let text = std::fs::read_to_string(&copy).unwrap();
    let at = text.lines().position(|l| l == "baseline = \"slow\"").expect("the copy keeps [analysis]") + 1;
    std::fs::write(&copy, text.replace("baseline = \"slow\"", "baseline = \"nope\"")).unwrap();
    let o = pinstudy(&[&"report", &a]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{}:{at}:12: [analysis] baseline: no point `nope`", copy.display())),
        "{err}"
    );
}
