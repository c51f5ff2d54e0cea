//! `documentation/index.html`: what each variable is, with its defaults, from the table.

use crate::table::{self, real_text};
use crate::{attribute_rules as rules, Causality, Model, Type, Value, Variable};

/// The `start` attribute's text of `v` in `default`, where the variable carries one.
pub fn start_text<M>(v: &Variable<M>, default: &M) -> Option<String> {
    if !rules::requires_start(v.causality, v.variability, v.initial) {
        return None;
    }
    Some(match v.get(default) {
        Value::Real(x) => real_text(x),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => s,
    })
}

fn escape(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
}

/// `documentation/index.html` of `M` for the archive of FMI `version` ("2.0", "3.0"), the
/// types spelled by `spell` as that version names them.
pub fn page<M: Model>(version: &str, spell: impl Fn(Type) -> &'static str) -> Result<String, String> {
    let vars = table::checked::<M>()?;
    let info = M::INFO;
    let default = M::new();
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">");
    h.push_str(&format!("<title>{}</title>", escape(info.name)));
    h.push_str("<style>body{font-family:sans-serif;max-width:70em;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}</style>");
    h.push_str("</head><body>\n");
    h.push_str(&format!(
        "<h1>{} ({} {})</h1>\n<p>{}</p>\n",
        escape(info.name),
        escape(info.identifier),
        escape(info.version),
        escape(info.description)
    ));
    h.push_str(&format!(
        "<p>FMI {version} co-simulation. Default experiment: {} s to {} s, step {} s. Variable communication steps: {}. FMU state get/set/serialize: yes.</p>\n",
        info.start_time, info.stop_time, info.step_size, if info.variable_step { "yes" } else { "no" }
    ));
    for (title, pick) in [
        ("Parameters", &[Causality::Parameter, Causality::CalculatedParameter][..]),
        ("Inputs", &[Causality::Input][..]),
        ("Outputs", &[Causality::Output][..]),
    ] {
        h.push_str(&format!("<h2>{title}</h2>\n<table><tr><th>name</th><th>type</th><th>unit</th><th>default</th><th>range</th><th>description</th></tr>\n"));
        for v in vars.iter().filter(|v| pick.contains(&v.causality)) {
            let range = escape(&v.range_text(real_text).unwrap_or_default());
            h.push_str(&format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                escape(&v.name),
                spell(v.ty()),
                v.unit.unwrap_or(""),
                start_text(v, &default).map(|s| escape(&s)).unwrap_or_default(),
                range,
                escape(&v.description)
            ));
        }
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}
