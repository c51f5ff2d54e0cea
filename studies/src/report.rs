//! A Markdown page gathering a study's runs: one table row of metrics per run (per case for
//! sweeps), the sweep plots, then each run's plots, linked by paths relative to the page.

use crate::metrics::{Layout, Metrics, Options, Setup};
use crate::plots::{Figure, SweepPoint};
use crate::table::Table;
use crate::{io_err, Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// One run (case) of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct RunEntry {
    /// The run's name: its case name (from the run's JSON summary), else the CSV's file stem.
    pub name: String,
    /// The values this case set (a sweep case's parameters); one table column per key.
    pub(crate) case_values: BTreeMap<String, String>,
    /// The master's run status ("completed", "failed", ...), if known.
    pub(crate) status: Option<String>,
    pub(crate) metrics: Metrics,
    /// The run's own plots (orbit, radius, speed), if they were written.
    pub figures: Vec<Figure>,
}

/// A study's page.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct StudyReport {
    /// The page's title (level-1 heading).
    pub title: String,
    /// Free Markdown shown under the title (what the study asks).
    pub description: String,
    /// The runs, one table row and one section of plots each.
    pub runs: Vec<RunEntry>,
    /// Plots of the whole study (sweep outcomes).
    pub figures: Vec<Figure>,
    /// The thresholds the metrics were computed with, for their definitions.
    pub options: Options,
}

/// `path` relative to the directory `base`, with `/` separators and spaces escaped for Markdown
/// links; `path` as given when the two share no root (one relative, one absolute).
pub(crate) fn relative_link(path: &Path, base: &Path) -> String {
    let p: Vec<Component> = path.components().filter(|c| *c != Component::CurDir).collect();
    let b: Vec<Component> = base.components().filter(|c| *c != Component::CurDir).collect();
    let rel = if path.is_absolute() != base.is_absolute() {
        path.to_path_buf()
    } else {
        let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
        let mut r = PathBuf::new();
        for _ in common..b.len() {
            r.push("..");
        }
        for c in &p[common..] {
            r.push(c.as_os_str());
        }
        r
    };
    let parts: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    parts.join("/").replace(' ', "%20")
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite()).map_or_else(|| "–".to_string(), |x| format!("{x:.digits$}"))
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// The metrics of the runs table as (header, key in [`crate::metrics::DEFINITIONS`], cell).
fn metric_cells(m: &Metrics) -> Vec<(&'static str, &'static str, String)> {
    let passed = match (m.passed_resonance, m.passed_from) {
        (true, Some(t)) => format!("from {t:.2} s"),
        _ => "no".into(),
    };
    vec![
        ("max r [mm]", "max_radius", format!("{:.3}", m.max_radius * 1e3)),
        ("max r/r0", "max_radius_ratio", format!("{:.3}", m.max_radius_ratio)),
        ("wall contact [s]", "wall_contact_time", format!("{:.3}", m.wall_contact_time)),
        ("wall contacts", "wall_contacts", m.wall_contacts.to_string()),
        ("full rub", "full_rub_onset", m.full_rub_onset.map_or("no".into(), |t| format!("from {t:.2} s"))),
        ("whirl/spin", "whirl_ratio", opt(m.whirl_ratio, 2)),
        ("backward", "backward_whirl", m.backward_whirl.map_or("–", yes_no).to_string()),
        ("pin impacts", "pin_impacts", m.pin_impacts.map_or("–".into(), |n| n.to_string())),
        ("reached [s]", "passage_at", opt(m.passage_at, 2)),
        ("passed", "passed_resonance", passed),
        ("captured", "captured", m.captured.map_or("–", yes_no).to_string()),
        ("max Ω/ω_n", "max_speed_ratio", opt(m.max_speed_ratio, 3)),
        ("final Ω/ω_n", "final_speed_ratio", opt(m.final_speed_ratio, 3)),
        (
            "pins in at [s]",
            "pins_inserted_at",
            if m.pins_fixed { "fixed".into() } else { opt(m.pins_inserted_at, 2) },
        ),
        (
            "wall after pins in [s]",
            "wall_contact_time_after_pins_in",
            opt(m.wall_contact_time_after_pins_in, 3),
        ),
        ("wall while pins in [s]", "wall_contact_time_pins_in", opt(m.wall_contact_time_pins_in, 3)),
    ]
}

/// The "Metric | Definition" table of the runs table's columns, from the metrics' own
/// definitions at the thresholds in effect.
fn definitions(m: &Metrics, opts: &Options) -> String {
    let rows = metric_cells(m).into_iter().map(|(h, k, _)| (format!("{h} (`{k}`)"), k));
    crate::metrics::definitions_table(rows, opts)
}

/// The page as Markdown; links are relative to `page_dir` (the folder the page is written to).
pub(crate) fn markdown(report: &StudyReport, page_dir: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", report.title);
    if !report.description.trim().is_empty() {
        let _ = writeln!(s, "{}\n", report.description.trim());
    }
    if !report.runs.is_empty() {
        let keys: Vec<&String> = {
            let mut k: Vec<&String> = report.runs.iter().flat_map(|r| r.case_values.keys()).collect();
            k.sort();
            k.dedup();
            k
        };
        let with_status = report.runs.iter().any(|r| r.status.is_some());
        let headers: Vec<&str> = metric_cells(&report.runs[0].metrics).into_iter().map(|(h, ..)| h).collect();
        let _ = writeln!(s, "## Runs\n");
        let mut head = vec!["case".to_string()];
        head.extend(keys.iter().map(|k| format!("`{}`", cell(k))));
        if with_status {
            head.push("status".into());
        }
        head.extend(headers.iter().map(|h| h.to_string()));
        let _ = writeln!(s, "| {} |", head.join(" | "));
        let _ = writeln!(s, "|{}", " --- |".repeat(head.len()));
        for r in &report.runs {
            let mut row = vec![cell(&r.name)];
            row.extend(keys.iter().map(|k| cell(r.case_values.get(*k).map_or("", String::as_str))));
            if with_status {
                row.push(cell(r.status.as_deref().unwrap_or("")));
            }
            row.extend(metric_cells(&r.metrics).into_iter().map(|(.., v)| v));
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
        let _ = writeln!(s, "\n{}", definitions(&report.runs[0].metrics, &report.options));
    }
    if !report.figures.is_empty() {
        let _ = writeln!(s, "## Study plots\n");
        for f in &report.figures {
            let _ = writeln!(s, "![{}]({})\n", f.caption, relative_link(&f.path, page_dir));
        }
    }
    for r in report.runs.iter().filter(|r| !r.figures.is_empty()) {
        let _ = writeln!(s, "## {}\n", r.name);
        for f in &r.figures {
            let _ = writeln!(s, "![{}]({})\n", f.caption, relative_link(&f.path, page_dir));
        }
    }
    s
}

/// Writes the report's Markdown page to `path` (links relative to its folder).
pub fn write(report: &StudyReport, path: &Path) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new(""));
    if !dir.as_os_str().is_empty() {
        std::fs::create_dir_all(dir).map_err(io_err(format!("creating {}", dir.display())))?;
    }
    std::fs::write(path, markdown(report, dir)).map_err(io_err(format!("writing {}", path.display())))
}

/// The part of the master's JSON run summary this crate reads (unknown fields are ignored).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default)]
pub(crate) struct RunSummary {
    pub(crate) case: String,
    pub(crate) status: String,
    pub(crate) case_values: BTreeMap<String, String>,
}

/// The runs of a master output folder: `results.csv` + `summary.json` (one run) or
/// `cases/NNNN.csv` + `cases/NNNN.json` (a sweep), in file-name order. Each run's metrics are
/// computed and, if `plots_dir` is given, its plots written there as `<stem>-orbit.svg`, ...
pub fn collect_runs(
    out_dir: &Path,
    layout: &Layout,
    setup: &Setup,
    opts: &Options,
    plots_dir: Option<&Path>,
) -> Result<Vec<RunEntry>> {
    collect_runs_with(out_dir, layout, &|_| None, setup, opts, plots_dir)
}

/// [`collect_runs`], with each case's own setup and plot name where `setup_of(case name)` knows
/// them (a folder's study: its cases set the pin count, the gap, ...; its plots are named as
/// `pinstudy run` names them), `setup` and the CSV's name elsewhere.
pub fn collect_runs_with(
    out_dir: &Path,
    layout: &Layout,
    setup_of: &dyn Fn(&str) -> Option<(Setup, String)>,
    setup: &Setup,
    opts: &Options,
    plots_dir: Option<&Path>,
) -> Result<Vec<RunEntry>> {
    let mut csvs: Vec<(PathBuf, PathBuf)> = Vec::new();
    let single = out_dir.join("results.csv");
    if single.is_file() {
        csvs.push((single, out_dir.join("summary.json")));
    }
    let cases = out_dir.join("cases");
    if cases.is_dir() {
        let rd = std::fs::read_dir(&cases).map_err(io_err(format!("listing {}", cases.display())))?;
        let mut found: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        found.sort();
        csvs.extend(found.into_iter().map(|p| {
            let j = p.with_extension("json");
            (p, j)
        }));
    }
    if csvs.is_empty() {
        return Err(Error::Invalid(format!("{}: no results.csv and no cases/*.csv", out_dir.display())));
    }
    let mut runs = Vec::with_capacity(csvs.len());
    for (csv, json) in csvs {
        let summary: Option<RunSummary> = match std::fs::read_to_string(&json) {
            Ok(text) => Some(
                serde_json::from_str(&text)
                    .map_err(|e| Error::Invalid(format!("{}: {e}", json.display())))?,
            ),
            Err(_) => None,
        };
        let stem = csv.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        let name = summary
            .as_ref()
            .map(|s| s.case.clone())
            .filter(|c| !c.is_empty())
            .unwrap_or_else(|| stem.clone());
        let table = Table::from_path(&csv)?;
        let own = setup_of(&name);
        let (setup, stem) = own.as_ref().map_or((setup, &stem), |(s, n)| (s, n));
        let metrics = Metrics::compute(&table, layout, setup, opts)?;
        let figures = match plots_dir {
            Some(d) => crate::plots::run_plots(&table, layout, setup, &metrics, stem, d)?,
            None => Vec::new(),
        };
        runs.push(RunEntry {
            name,
            case_values: summary.as_ref().map(|s| s.case_values.clone()).unwrap_or_default(),
            status: summary.map(|s| s.status),
            metrics,
            figures,
        });
    }
    Ok(runs)
}

/// A metric of [`Metrics`] by its field name as a number (booleans 0/1); `None` if absent/null.
pub(crate) fn metric_value(m: &Metrics, name: &str) -> Option<f64> {
    let v = serde_json::to_value(m).ok()?;
    match v.get(name)? {
        serde_json::Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
        other => other.as_f64(),
    }
}

/// Sweep points from the runs: x = the case value `x_key` (as a number), group = the case value
/// `group_key` (or "all"), y = the metric `metric`. Runs without a numeric x or metric are skipped.
pub fn sweep_points(
    runs: &[RunEntry],
    x_key: &str,
    group_key: Option<&str>,
    metric: &str,
) -> Result<Vec<SweepPoint>> {
    if let Some(r) = runs.first() {
        if serde_json::to_value(&r.metrics).ok().and_then(|v| v.get(metric).cloned()).is_none() {
            return Err(Error::Invalid(format!("no metric `{metric}`")));
        }
    }
    let pts: Vec<SweepPoint> = runs
        .iter()
        .filter_map(|r| {
            let x = r.case_values.get(x_key)?.trim().parse::<f64>().ok()?;
            let group = group_key.map_or(Some("all".to_string()), |g| r.case_values.get(g).cloned())?;
            Some(SweepPoint { x, group, y: metric_value(&r.metrics, metric)? })
        })
        .collect();
    if pts.is_empty() {
        let by = group_key.map_or(String::new(), |g| format!(" and `{g}`"));
        return Err(Error::Invalid(format!(
            "no run has a numeric case value `{x_key}`{by} and a value of `{metric}`"
        )));
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::tests::spiral_then_backward_roll;
    use crate::metrics::{Layout, Options, Setup};

    #[test]
    fn relative_links() {
        assert_eq!(relative_link(Path::new("/out/s/plots/a.svg"), Path::new("/out/s")), "plots/a.svg");
        assert_eq!(relative_link(Path::new("/out/x/a b.svg"), Path::new("/out/s")), "../x/a%20b.svg");
        assert_eq!(relative_link(Path::new("out/a.svg"), Path::new("./out")), "a.svg");
        assert_eq!(relative_link(Path::new("a.svg"), Path::new("")), "a.svg");
    }

    #[test]
    fn page_has_a_row_per_case_and_relative_images() {
        let setup = Setup::appendix_a().without_pins();
        let (tab, _) = spiral_then_backward_roll(&setup);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let runs: Vec<RunEntry> = ["0.5", "1.0"]
            .iter()
            .enumerate()
            .map(|(k, v)| RunEntry {
                name: format!("case {k}"),
                case_values: [("rotor.pin.mu".to_string(), v.to_string())].into(),
                status: Some("completed".into()),
                metrics: m.clone(),
                figures: vec![Figure {
                    caption: "orbit".into(),
                    path: dir.path().join(format!("runs/{k}-orbit.svg")),
                }],
            })
            .collect();
        let rep = StudyReport {
            title: "S6 run-up".into(),
            description: "Minimum torque, no pins.".into(),
            runs,
            figures: vec![Figure {
                caption: "wall contact vs mu".into(),
                path: dir.path().join("sweep.svg"),
            }],
            options: Options::default(),
        };
        let page = dir.path().join("report.md");
        write(&rep, &page).unwrap();
        let md = std::fs::read_to_string(&page).unwrap();
        assert!(md.starts_with("# S6 run-up\n"));
        assert!(md.contains("| case | `rotor.pin.mu` | status | max r [mm] |"), "{md}");
        assert!(md.contains("| case 0 | 0.5 | completed | 5.000 | 1.000 | 12.000 | 1 | from 7."), "{md}");
        assert!(md.contains("| -10.00 | yes |"), "{md}");
        assert!(md.contains("![orbit](runs/1-orbit.svg)"));
        assert!(md.contains("![wall contact vs mu](sweep.svg)"));
        // Header and separator have the same number of cells.
        // The runs table, before the table of definitions under it.
        let runs = md.split("| Metric | Definition |").next().unwrap();
        let lines: Vec<&str> = runs.lines().filter(|l| l.starts_with('|')).collect();
        assert_eq!(lines.len(), 4);
        assert!(md.contains("| passed (`passed_resonance`) | sustained passage"), "{md}");
        assert!(lines.iter().all(|l| l.matches(" |").count() == lines[0].matches(" |").count()), "{lines:?}");
    }

    #[test]
    fn collects_a_sweep_folder_and_its_sweep_points() {
        let setup = Setup::appendix_a().without_pins();
        let (tab, _) = spiral_then_backward_roll(&setup);
        let dir = tempfile::tempdir().unwrap();
        let cases = dir.path().join("cases");
        std::fs::create_dir_all(&cases).unwrap();
        // Write the synthetic run as the master would, every 10th row, twice with different values.
        for (k, mu) in ["0.3", "0.56"].iter().enumerate() {
            let mut text = tab.names().join(",") + "\n";
            for row in (0..tab.len()).step_by(10) {
                let cells: Vec<String> =
                    tab.names().iter().map(|n| tab.column(n).unwrap()[row].to_string()).collect();
                text += &(cells.join(",") + "\n");
            }
            std::fs::write(cases.join(format!("{k:04}.csv")), text).unwrap();
            let json = format!(
                r#"{{"study":"s","case":"mu={mu}","status":"completed","case_values":{{"rotor.wall.mu":"{mu}","n":"4"}},"extra":1}}"#
            );
            std::fs::write(cases.join(format!("{k:04}.json")), json).unwrap();
        }
        let plots = dir.path().join("plots");
        let runs =
            collect_runs(dir.path(), &Layout::default(), &setup, &Options::default(), Some(&plots)).unwrap();
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[1].name, "mu=0.56");
        assert_eq!(runs[0].status.as_deref(), Some("completed"));
        assert_eq!(runs[0].figures.len(), 3);
        assert!(plots.join("0001-orbit.svg").is_file());
        let pts = sweep_points(&runs, "rotor.wall.mu", Some("n"), "wall_contact_time").unwrap();
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[1].x, 0.56);
        assert_eq!(pts[1].group, "4");
        assert!((pts[0].y - 12.0).abs() < 0.02, "{}", pts[0].y);
        assert_eq!(metric_value(&runs[0].metrics, "full_rub"), Some(1.0));
        assert!(sweep_points(&runs, "rotor.wall.mu", None, "no_such_metric").is_err());
        assert!(collect_runs(&plots, &Layout::default(), &setup, &Options::default(), None).is_err());
    }
}
