//! Text that every report shares: numbers as its tables show them, and the "Definitions"
//! section of the outputs it shows (so that the ensemble and the comparison reports read alike).

use crate::metrics::{self, Options};
use std::fmt::Write as _;

/// A number as the report shows it: 4 significant digits.
pub(crate) fn num(s: &str) -> String {
    match s.parse::<f64>() {
        Ok(x) if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) => format!("{x:.3e}"),
        Ok(x) => format!("{}", (x * 1e4).round() / 1e4),
        Err(_) => s.to_string(),
    }
}

/// What a `final:` output is (the master's, not a rotor metric).
const FINAL_DEFINITION: &str = "`final:<instance>.<variable>`: the recorded variable at the end of the run (the master's last communication point)";

/// "## Definitions" of these outputs (repeats allowed), in their order: each `metric:` output's
/// from [`crate::metrics::DEFINITIONS`], one line for all `final:` outputs; empty if neither.
pub(crate) fn definitions_of<'a>(outputs: impl IntoIterator<Item = &'a str>, opts: &Options) -> String {
    let mut metrics: Vec<&str> = Vec::new();
    let mut finals = false;
    for o in outputs {
        finals |= o.starts_with("final:");
        if let Some(m) = o.strip_prefix("metric:") {
            if !metrics.contains(&m) {
                metrics.push(m);
            }
        }
    }
    if metrics.is_empty() && !finals {
        return String::new();
    }
    let rows = metrics.iter().map(|m| (format!("`metric:{m}`"), *m));
    let mut md = format!("## Definitions\n\n{}", metrics::definitions_table(rows, opts));
    if finals {
        let _ = writeln!(md, "\n{FINAL_DEFINITION}.");
    }
    md.push('\n');
    md
}
