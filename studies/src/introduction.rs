//! The introduction of a study's report, generated from the study as it ran: the experiment,
//! the values every run shares, each point with the values that define it and the random
//! draws, then the study file's header comment as the author's notes. A modified copy of a
//! study so reports its own points, whatever its comment still says.

use master::cases::cell;
use master::sampling::{Design, Distribution};
use master::study::{Case, Study};
use std::fmt::Write as _;

/// Points listed before the rest are only counted (a grid can have thousands).
const MAX_POINTS: usize = 60;

/// "## The study" (and "### Author's notes" with `notes`, if not empty).
pub fn introduction(study: &Study, notes: &str) -> String {
    let mut md = String::from("## The study\n\n");
    md.push_str(&shared_values(study));
    if let Some(sweep) = &study.sweep {
        let (total, listed) = points(study);
        md.push_str(&points_table(total, &listed));
        md.push_str(&draws(sweep));
    }
    if !notes.trim().is_empty() {
        let _ = writeln!(md, "### Author's notes\n\n{}\n", notes.trim());
    }
    md
}

/// The experiment and the parameters the study sets for every run.
fn shared_values(study: &Study) -> String {
    let e = &study.experiment;
    let mut md = format!(
        "Every run: {} s to {} s, communication step {} s, {}",
        cell(&toml::Value::Float(e.start)),
        cell(&toml::Value::Float(e.stop)),
        cell(&toml::Value::Float(e.step)),
        e.algorithm.name()
    );
    let set: Vec<String> = study
        .fmus
        .iter()
        .flat_map(|f| {
            f.parameters
                .iter()
                .map(move |a| format!("`{}.{}` = {}", f.name.value, a.name.value, cell(&a.value.value)))
        })
        .collect();
    if set.is_empty() {
        md.push_str("; the FMUs' own start values.\n\n");
    } else {
        let _ = writeln!(md, "; set by the study: {}.\n", set.join(", "));
    }
    md
}

/// How many points, and the first [`MAX_POINTS`] with the values that define them: an
/// ensemble's grid points (without the random draws), or every case of a sweep.
fn points(study: &Study) -> (usize, Vec<(String, Vec<String>)>) {
    let Some(sweep) = &study.sweep else { return (0, Vec::new()) };
    let per = sweep.runs_per_point();
    let random: Vec<&str> = sweep.random().iter().map(|r| r.name.value.as_str()).collect();
    let n = if sweep.design().is_some() { sweep.len() / per } else { sweep.len() };
    let listed = (0..n.min(MAX_POINTS))
        .map(|i| {
            let case: Case = sweep.case(i * per);
            let name = if sweep.design().is_some() {
                let (_, grid) = sweep.grid_point(i * per);
                crate::compare::point_name(&sweep.grid_columns(), &grid)
            } else {
                case.name.clone()
            };
            let values = case
                .values
                .iter()
                .filter(|a| !random.contains(&a.name.value.as_str()))
                .map(|a| format!("`{}` = {}", a.name.value, cell(&a.value.value)))
                .collect();
            (name, values)
        })
        .collect();
    (n, listed)
}

/// The table of [`points`]: `listed` of `total`.
fn points_table(total: usize, listed: &[(String, Vec<String>)]) -> String {
    let mut md = format!("Points ({total}):\n\n| point | values |\n|---|---|\n");
    for (name, values) in listed {
        let v = if values.is_empty() { "the study's own".to_string() } else { values.join(", ") };
        let _ = writeln!(md, "| `{}` | {} |", name.replace('|', "\\|"), v.replace('|', "\\|"));
    }
    if total > MAX_POINTS {
        let _ = writeln!(md, "| … | {} more |", total - MAX_POINTS);
    }
    md.push('\n');
    md
}

/// How an ensemble draws its runs at each point.
fn draws(sweep: &master::cases::Sweep) -> String {
    let Some(design) = sweep.design() else { return String::new() };
    let design = match design {
        Design::MonteCarlo => "Monte Carlo",
        Design::LatinHypercube => "Latin hypercube",
        Design::Sobol => "Sobol' (Saltelli)",
    };
    let vars: Vec<String> =
        sweep.random().iter().map(|r| format!("`{}` {}", r.name.value, distribution(&r.dist))).collect();
    format!(
        "Each point runs {} times ({design} design, seed {}), drawing {}.\n\n",
        sweep.runs_per_point(),
        sweep.seed(),
        vars.join("; ")
    )
}

/// A distribution in words.
fn distribution(d: &Distribution) -> String {
    let f = |x: f64| cell(&toml::Value::Float(x));
    match d {
        Distribution::Uniform { lo, hi } => format!("uniform in [{}, {}]", f(*lo), f(*hi)),
        Distribution::Normal { mean, std, min, max } => {
            let cut = match (min, max) {
                (None, None) => String::new(),
                (a, b) => {
                    format!(", truncated to [{}, {}]", a.map_or("-inf".into(), f), b.map_or("inf".into(), f))
                }
            };
            format!("normal with mean {} and std {}{cut}", f(*mean), f(*std))
        }
        Distribution::LogNormal { mu, sigma } => format!("log-normal, exp(N({}, {}))", f(*mu), f(*sigma)),
        Distribution::Choice(v) => {
            format!("one of {}", v.iter().map(cell).collect::<Vec<_>>().join(", "))
        }
        Distribution::Perturb { s } => format!("its value plus a uniform perturbation in [-{0}, {0}]", f(*s)),
    }
}
