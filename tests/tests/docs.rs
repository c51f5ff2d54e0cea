//! The project's documents against the packed FMUs: every variable a document names must exist
//! in the FMU it names, with the causality, variability, type, unit and default the document
//! claims; every FMU variable must be listed in `docs/fmus.md`. Needs `cargo xtask pack` first
//! (FMUs from `target/fmu`, or from `$FMU_DIR`).
//!
//! What counts as a claim (the convention `docs/fmus.md` states for its readers):
//! * A Markdown table whose first header cell is `rotor variable`, `pins variable` or
//!   `controller variable`: every body row's first cell must be one backticked name without
//!   prefix; columns headed `causality`, `variability`, `type`, `unit`, `default` are compared
//!   with the XML (`–` = none; a default that is neither a number nor a Boolean is prose).
//! * Anywhere outside code blocks, a backticked span containing `rotor.NAME`, `pins.NAME` or
//!   `controller.NAME` (file names such as `rotor.fmu`, `pins.rs` excepted).
//! * Inside code blocks, a quoted string `"rotor.NAME"` etc. (study-file connections).
//!
//! An index written as one lowercase letter (`pin[i].force`, `f_res[k]`) stands for the FMU's
//! indices: `[1]` must exist. The names are checked against the real `modelDescription.xml`;
//! nothing here generates the documents.

use master::archive::{read_model_description, Limits};
use master::model_description::{ModelDescription, ScalarVariable};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use system_tests::root;

const FMUS: [&str; 3] = ["rotor", "pins", "controller"];
/// The documents checked for names.
const DOCS: [&str; 4] = ["docs/model.md", "docs/fmus.md", "ARCHITECTURE.md", "README.md"];
/// The document that must list every variable of every FMU.
const REFERENCE: &str = "docs/fmus.md";

fn fmu_dir() -> PathBuf {
    std::env::var_os("FMU_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target").join("fmu"))
}

fn load_fmus() -> BTreeMap<&'static str, ModelDescription> {
    FMUS.iter()
        .map(|&f| {
            let path = fmu_dir().join(format!("{f}.fmu"));
            assert!(path.exists(), "{} is missing: run `cargo xtask pack` first", path.display());
            let xml = read_model_description(&path, &Limits::default()).unwrap_or_else(|e| panic!("{e}"));
            (f, ModelDescription::parse(&xml, &path).unwrap_or_else(|e| panic!("{e}")))
        })
        .collect()
}

/// One name a document claims, with the table cells that describe it (header -> cell).
#[derive(Debug, Clone)]
struct Claim {
    file: String,
    line: usize,
    fmu: String,
    name: String,
    cells: Vec<(String, String)>,
    /// From a variable table (counts for completeness when in [`REFERENCE`]).
    table: bool,
}

/// Cells of a table row `| a | b |`, split at `|` not escaped as `\|`.
fn cells(line: &str) -> Vec<String> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    let mut out = vec![String::new()];
    let mut chars = t.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                out.last_mut().expect("one cell").push('|');
                chars.next();
            }
            '|' => out.push(String::new()),
            _ => out.last_mut().expect("one cell").push(c),
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

fn is_separator(line: &str) -> bool {
    let c = cells(line);
    !c.is_empty() && c.iter().all(|x| !x.is_empty() && x.chars().all(|ch| matches!(ch, '-' | ':' | ' ')))
}

/// The FMU of a variable table's first header cell (`rotor variable` -> rotor).
fn table_fmu(header: &str) -> Option<&'static str> {
    let h = header.trim_matches('`').trim();
    FMUS.iter().copied().find(|f| h == format!("{f} variable"))
}

fn name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '[' | ']')
}

/// `rotor.NAME`, `pins.NAME`, `controller.NAME` tokens in `text`, as (fmu, name).
fn prefixed(text: &str) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    for fmu in FMUS {
        let pat = format!("{fmu}.");
        let mut from = 0;
        while let Some(k) = text[from..].find(&pat) {
            let at = from + k;
            from = at + pat.len();
            // A token of its own: not the tail of a longer word or path (`fmu-rotor.x`, `a/pins.rs`).
            let before = text[..at].chars().next_back();
            if before.is_some_and(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '/' | '.' | ':')) {
                continue;
            }
            let rest: String = text[from..].chars().take_while(|&c| name_char(c)).collect();
            let name = rest.trim_end_matches('.').to_string();
            if name.is_empty() {
                continue;
            }
            let file_like = ["fmu", "rs", "toml", "md", "xml", "csv", "json", "py", "so"]
                .iter()
                .any(|ext| name == *ext || name.ends_with(&format!(".{ext}")));
            if !file_like {
                out.push((fmu, name));
            }
        }
    }
    out
}

/// Backticked spans of a line outside code blocks.
fn backticked(line: &str) -> Vec<&str> {
    line.split('`').skip(1).step_by(2).collect()
}

/// Quoted strings of a line inside a code block.
fn quoted(line: &str) -> Vec<&str> {
    line.split('"').skip(1).step_by(2).collect()
}

/// Every claim of one Markdown document; malformed variable-table rows are errors.
fn claims(file: &str, text: &str) -> (Vec<Claim>, Vec<String>) {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut errors = Vec::new();
    let mut fence = false;
    // Inside a table: its FMU (None for other tables) and its header.
    let mut table: Option<(Option<&'static str>, Vec<String>)> = None;
    let push = |out: &mut Vec<Claim>, line: usize, fmu: &str, name: String, cells, table| {
        out.push(Claim { file: file.to_string(), line, fmu: fmu.to_string(), name, cells, table })
    };
    for (i, &line) in lines.iter().enumerate() {
        let n = i + 1;
        if line.trim_start().starts_with("```") {
            fence = !fence;
            table = None;
            continue;
        }
        if fence {
            for q in quoted(line) {
                for (fmu, name) in prefixed(q) {
                    push(&mut out, n, fmu, name, Vec::new(), false);
                }
            }
            continue;
        }
        for span in backticked(line) {
            for (fmu, name) in prefixed(span) {
                push(&mut out, n, fmu, name, Vec::new(), false);
            }
        }
        if !line.trim_start().starts_with('|') {
            table = None;
            continue;
        }
        match &table {
            None => {
                // A header row: the next line must be the separator.
                if lines.get(i + 1).is_some_and(|l| is_separator(l)) {
                    let head = cells(line);
                    let fmu = head.first().and_then(|h| table_fmu(h));
                    table = Some((fmu, head.iter().map(|h| h.to_lowercase()).collect()));
                }
            }
            Some((fmu, head)) => {
                if is_separator(line) {
                    continue;
                }
                let Some(fmu) = *fmu else { continue };
                let row = cells(line);
                let first = row.first().map(String::as_str).unwrap_or("");
                let name = first.strip_prefix('`').and_then(|s| s.strip_suffix('`'));
                match name {
                    Some(name) if !name.is_empty() && name.chars().all(name_char) => {
                        let cells = head.iter().cloned().zip(row.iter().cloned()).skip(1).collect();
                        push(&mut out, n, fmu, name.to_string(), cells, true);
                    }
                    _ => errors.push(format!(
                        "{file}:{n}: a `{fmu} variable` row must start with one backticked name, not `{first}`"
                    )),
                }
            }
        }
    }
    (out, errors)
}

/// `pin[i].force` -> `pin[1].force`: the name to look up.
fn instance_of(name: &str) -> String {
    let mut out = String::new();
    let b = name.as_bytes();
    let mut k = 0;
    while k < b.len() {
        if b[k] == b'[' && k + 2 < b.len() && b[k + 1].is_ascii_lowercase() && b[k + 2] == b']' {
            out.push_str("[1]");
            k += 3;
        } else {
            out.push(b[k] as char);
            k += 1;
        }
    }
    out
}

/// `pin[3].force` and `pin[i].force` -> `pin[#].force`: the family a name belongs to.
fn family(name: &str) -> String {
    let mut out = String::new();
    let mut rest = name;
    while let Some(k) = rest.find('[') {
        out.push_str(&rest[..k]);
        match rest[k..].find(']') {
            Some(e) => {
                out.push_str("[#]");
                rest = &rest[k + e + 1..];
            }
            None => {
                rest = &rest[k..];
                break;
            }
        }
    }
    out.push_str(rest);
    out
}

fn same_number(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-4 * a.abs().max(b.abs())
}

/// Compare the table cells of a claim with the variable; returns the disagreements.
fn compare_cells(c: &Claim, v: &ScalarVariable) -> Vec<String> {
    let mut bad = Vec::new();
    let none = |s: &str| s.is_empty() || s == "–" || s == "-";
    for (head, cell) in &c.cells {
        let cell = cell.trim_matches('`').trim();
        let ok = match head.as_str() {
            "causality" => cell == v.causality.as_str(),
            "variability" => cell == v.variability.as_str(),
            "type" => cell == v.ty.to_string(),
            "unit" => match &v.unit {
                Some(u) => cell == u,
                None => none(cell),
            },
            "default" => {
                let start = v.start.as_ref().and_then(|s| s.as_f64());
                if none(cell) {
                    start.is_none()
                } else if let Ok(x) = cell.parse::<f64>() {
                    start.is_some_and(|s| same_number(x, s))
                } else if cell == "true" || cell == "false" {
                    start == Some(if cell == "true" { 1.0 } else { 0.0 })
                } else {
                    true // prose: not compared
                }
            }
            _ => true,
        };
        if !ok {
            let xml = match head.as_str() {
                "causality" => v.causality.as_str().to_string(),
                "variability" => v.variability.as_str().to_string(),
                "type" => v.ty.to_string(),
                "unit" => v.unit.clone().unwrap_or_else(|| "(none)".into()),
                _ => v.start.as_ref().map_or("(none)".into(), |s| s.to_string()),
            };
            bad.push(format!("{head} is `{cell}` in the document but `{xml}` in the FMU"));
        }
    }
    bad
}

/// Every problem with `claims` against the FMUs.
fn check(claims: &[Claim], fmus: &BTreeMap<&'static str, ModelDescription>) -> Vec<String> {
    let mut problems = Vec::new();
    for c in claims {
        let md = &fmus[c.fmu.as_str()];
        let look = instance_of(&c.name);
        match md.variable(&look) {
            None => {
                let near = md
                    .names()
                    .min_by_key(|n| strsim_distance(n, &look))
                    .map(|n| format!(" (closest: `{n}`)"))
                    .unwrap_or_default();
                problems.push(format!(
                    "{}:{}: `{}.{}` is not a variable of {}.fmu{near}",
                    c.file, c.line, c.fmu, c.name, c.fmu
                ));
            }
            Some(v) => {
                for b in compare_cells(c, v) {
                    problems.push(format!("{}:{}: `{}.{}`: {b}", c.file, c.line, c.fmu, c.name));
                }
            }
        }
    }
    problems
}

/// Levenshtein distance, for the "closest" hint only.
fn strsim_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur.push((prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

fn read(rel: &str) -> String {
    let p: &Path = &root().join(rel);
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn all_claims() -> Vec<Claim> {
    let mut all = Vec::new();
    let mut errors = Vec::new();
    for d in DOCS {
        let (c, e) = claims(d, &read(d));
        all.extend(c);
        errors.extend(e);
    }
    assert!(errors.is_empty(), "malformed variable tables:\n{}", errors.join("\n"));
    all
}

#[test]
fn every_documented_variable_exists_as_documented() {
    let fmus = load_fmus();
    let claims = all_claims();
    for f in FMUS {
        let n = claims.iter().filter(|c| c.fmu == f && c.table && c.file == REFERENCE).count();
        assert!(n > 0, "{REFERENCE} has no `{f} variable` table");
    }
    let problems = check(&claims, &fmus);
    assert!(problems.is_empty(), "{} problem(s):\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn every_fmu_variable_is_in_the_reference_tables() {
    let fmus = load_fmus();
    let claims = all_claims();
    let mut missing = Vec::new();
    for (f, md) in &fmus {
        let documented: BTreeSet<String> = claims
            .iter()
            .filter(|c| c.table && c.file == REFERENCE && c.fmu == *f)
            .map(|c| family(&c.name))
            .collect();
        let mut seen = BTreeSet::new();
        for v in &md.variables {
            let fam = family(&v.name);
            if !documented.contains(&fam) && seen.insert(fam.clone()) {
                missing.push(format!("{f}.fmu: `{}` ({})", v.name, v.causality.as_str()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "variables missing from the `... variable` tables of {REFERENCE}:\n{}",
        missing.join("\n")
    );
}

/// The checker itself: a misspelt or wrongly described name in any of the three places fails,
/// the correct ones pass.
#[test]
fn the_check_catches_misspellings_and_wrong_cells() {
    let fmus = load_fmus();
    let doc = "\
Wire `rotor.pin[1].force_peak` into `pins.pin[i].force`, not `rotor.pin[1].forcepeak`.

| rotor variable | causality | unit | default | meaning |
|---|---|---|---|---|
| `wall.k` | parameter | N/m | 1e8 | fine |
| `wall.kk` | parameter | N/m | 1e8 | misspelt |
| `wall.mu` | input | 1 | 0.56 | wrong causality |
| `pin.k` | parameter | N/m | 8.1501e9 | rounded default, fine |
| `pin[i].angle` | parameter | rad | (i - 1) pi/2 | prose default, fine |
| `omega_n` | calculatedParameter | rad/s | 14 | has no start value |

| controller variable | unit |
|---|---|
| `r_estimate` | m |

```toml
\"controller.command\" = \"pins.comand\"
```
See `rotor.fmu` and `models/src/pins.rs`.
";
    let (c, errors) = claims("inline.md", doc);
    assert!(errors.is_empty(), "{errors:?}");
    let problems = check(&c, &fmus);
    let expect = [
        "inline.md:1: `rotor.pin[1].forcepeak`",
        "inline.md:6: `rotor.wall.kk`",
        "inline.md:7: `rotor.wall.mu`: causality",
        "inline.md:10: `rotor.omega_n`: default",
        "inline.md:14: `controller.r_estimate`",
        "inline.md:17: `pins.comand`",
    ];
    assert_eq!(problems.len(), expect.len(), "{problems:#?}");
    for (p, e) in problems.iter().zip(expect) {
        assert!(p.starts_with(e), "{p} should start with {e}");
    }
    let (_, errors) = claims("bad.md", "| pins variable | unit |\n|---|---|\n| moving | – |\n");
    assert_eq!(errors.len(), 1, "a row without a backticked name is an error: {errors:?}");
}

/// The repository's documents and code point to its own documents, not to files beside it.
#[test]
fn no_pointers_outside_the_repository() {
    // Spelt in pieces so that this file does not match itself.
    let (physics, design, shared) =
        (["PHYSICS", ".md"].concat(), ["DESIGN", ".md"].concat(), ["..", "/shared"].concat());
    let section_ref = |line: &str| {
        line.match_indices("PHYSICS ")
            .any(|(k, m)| line[k + m.len()..].starts_with(|c: char| c.is_ascii_digit()))
    };
    let mut hits = Vec::new();
    let mut stack = vec![root()];
    while let Some(dir) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&dir) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().to_string();
            if p.is_dir() {
                if !matches!(name.as_str(), "target" | ".venv" | ".git" | "results" | "node_modules")
                    && !name.starts_with('.')
                {
                    stack.push(p);
                }
                continue;
            }
            if !["rs", "toml", "md"].iter().any(|x| name.ends_with(&format!(".{x}"))) {
                continue;
            }
            let Ok(text) = std::fs::read_to_string(&p) else { continue };
            for (i, line) in text.lines().enumerate() {
                if line.contains(&physics)
                    || line.contains(&design)
                    || line.contains(&shared)
                    || section_ref(line)
                {
                    hits.push(format!(
                        "{}:{}: {}",
                        p.strip_prefix(root()).unwrap_or(&p).display(),
                        i + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(
        hits.is_empty(),
        "pointers to documents outside the repository (use docs/model.md):\n{}",
        hits.join("\n")
    );
}
