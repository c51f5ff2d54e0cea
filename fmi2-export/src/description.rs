//! `modelDescription.xml` and `documentation/index.html`, generated from the variable table.

use crate::logger::CATEGORIES;
use crate::variable::{assign_value_references, check_table, rules, Causality, Type, Value, Variable};
use crate::Model;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;
use sha2::{Digest, Sha256};

/// SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of every unit a table may use.
const UNITS: &[(&str, [i8; 8])] = &[
    ("1", [0, 0, 0, 0, 0, 0, 0, 0]),
    ("kg", [1, 0, 0, 0, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0, 0, 0, 0]),
    ("s", [0, 0, 1, 0, 0, 0, 0, 0]),
    ("rad", [0, 0, 0, 0, 0, 0, 0, 1]),
    ("1/s", [0, 0, -1, 0, 0, 0, 0, 0]),
    ("Hz", [0, 0, -1, 0, 0, 0, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0, 0, 0, 0]),
    ("rad/s", [0, 0, -1, 0, 0, 0, 0, 1]),
    ("N", [1, 1, -2, 0, 0, 0, 0, 0]),
    ("N/m", [1, 0, -2, 0, 0, 0, 0, 0]),
    ("Pa", [1, -1, -2, 0, 0, 0, 0, 0]),
    ("N.s", [1, 1, -1, 0, 0, 0, 0, 0]),
    ("N.s/m", [1, 0, -1, 0, 0, 0, 0, 0]),
    ("N.m", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("N.m.s/rad", [1, 2, -1, 0, 0, 0, 0, -1]),
    ("J", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0, 0, 0, 0, 0]),
    ("kg.m2/s", [1, 2, -1, 0, 0, 0, 0, 0]),
];
const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// The table with value references assigned and checked.
pub fn table<M: Model>() -> Result<Vec<Variable<M>>, String> {
    let mut vars = M::variables();
    assign_value_references(&mut vars);
    check_table(&vars)?;
    for v in &vars {
        if let Some(u) = v.unit {
            if !UNITS.iter().any(|(n, _)| *n == u) {
                return Err(format!("variable {}: unit {u:?} is not in the unit table", v.name));
            }
        }
    }
    Ok(vars)
}

/// The GUID: a hash of the whole description (with the GUID left out), so any change of the
/// interface, a default or a capability gives a new one.
pub fn guid<M: Model>() -> Result<String, String> {
    let xml = render::<M>("")?;
    let h = Sha256::digest(xml.as_bytes());
    let hex: String = h.iter().take(16).map(|b| format!("{b:02x}")).collect();
    Ok(format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32]))
}

/// Length of a GUID's text, `{8-4-4-4-12}` hex digits.
const GUID_LEN: usize = 38;

/// A binary's own GUID, computed at its first `fmi2Instantiate` and read by every instance after
/// (rendering and hashing the XML cost about 2 M instructions, 1 % of a 20 s closed-loop run).
/// A constant of the binary, not state; kept inline, without heap, so that unloading the
/// library leaves nothing allocated behind.
/// Typed by its model, so that one cell cannot serve two.
pub struct OwnGuid<M>(std::sync::OnceLock<[u8; GUID_LEN]>, std::marker::PhantomData<fn() -> M>);

impl<M: Model> OwnGuid<M> {
    pub const fn new() -> OwnGuid<M> {
        OwnGuid(std::sync::OnceLock::new(), std::marker::PhantomData)
    }

    /// [`guid`] of `M`, computed once.
    pub fn get(&self) -> Result<String, String> {
        if let Some(b) = self.0.get() {
            return Ok(String::from_utf8_lossy(b).into_owned());
        }
        let g = guid::<M>()?;
        let bytes = g.as_bytes().try_into().map_err(|_| format!("GUID {g} is not {GUID_LEN} characters"))?;
        // Another thread may have set it first: the same value.
        let _ = self.0.set(bytes);
        Ok(g)
    }
}

impl<M: Model> Default for OwnGuid<M> {
    fn default() -> OwnGuid<M> {
        OwnGuid::new()
    }
}

/// `modelDescription.xml` of `M`, schema-valid for FMI 2.0 co-simulation.
pub fn model_description<M: Model>() -> Result<String, String> {
    render::<M>(&guid::<M>()?)
}

/// Shortest text that parses back to the same f64 (Rust's `Display` and `LowerExp` guarantee
/// the round trip): positional, unless that runs past 24 characters (`f64::MIN_POSITIVE`, the
/// lower bound that stands for `> 0`, has 310), then in exponent form.
fn real(x: f64) -> String {
    let text = format!("{x}");
    if text.len() > 24 {
        format!("{x:e}")
    } else {
        text
    }
}

fn start_of<M>(v: &Variable<M>, default: &M) -> Option<String> {
    if !rules::requires_start(v.causality, v.variability, v.initial) {
        return None;
    }
    Some(match v.get(default) {
        Value::Real(x) => real(x),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => s,
    })
}

fn render<M: Model>(guid: &str) -> Result<String, String> {
    let vars = table::<M>()?;
    let info = M::INFO;
    let default = M::new();
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let err = |e: std::io::Error| e.to_string();
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).map_err(err)?;

    let mut root = BytesStart::new("fmiModelDescription");
    root.push_attribute(("fmiVersion", "2.0"));
    root.push_attribute(("modelName", info.name));
    root.push_attribute(("guid", guid));
    root.push_attribute(("description", info.description));
    root.push_attribute(("author", info.author));
    root.push_attribute(("version", info.version));
    root.push_attribute(("generationTool", concat!("fmi2-export ", env!("CARGO_PKG_VERSION"))));
    root.push_attribute(("variableNamingConvention", "structured"));
    root.push_attribute(("numberOfEventIndicators", "0"));
    w.write_event(Event::Start(root)).map_err(err)?;

    let mut cs = BytesStart::new("CoSimulation");
    cs.push_attribute(("modelIdentifier", info.identifier));
    cs.push_attribute((
        "canHandleVariableCommunicationStepSize",
        if info.variable_step { "true" } else { "false" },
    ));
    cs.push_attribute(("canNotUseMemoryManagementFunctions", "true"));
    cs.push_attribute(("canGetAndSetFMUstate", "true"));
    cs.push_attribute(("canSerializeFMUstate", "true"));
    w.write_event(Event::Empty(cs)).map_err(err)?;

    let mut used: Vec<&str> = vars.iter().filter_map(|v| v.unit).collect();
    used.sort_unstable();
    used.dedup();
    if !used.is_empty() {
        w.write_event(Event::Start(BytesStart::new("UnitDefinitions"))).map_err(err)?;
        for u in used {
            let exps = UNITS.iter().find(|(n, _)| *n == u).map(|(_, e)| *e).unwrap_or_default();
            let mut unit = BytesStart::new("Unit");
            unit.push_attribute(("name", u));
            w.write_event(Event::Start(unit)).map_err(err)?;
            let mut base = BytesStart::new("BaseUnit");
            let texts: Vec<(usize, String)> =
                exps.iter().enumerate().filter(|(_, e)| **e != 0).map(|(i, e)| (i, e.to_string())).collect();
            for (i, e) in &texts {
                base.push_attribute((BASE_NAMES[*i], e.as_str()));
            }
            w.write_event(Event::Empty(base)).map_err(err)?;
            w.write_event(Event::End(BytesEnd::new("Unit"))).map_err(err)?;
        }
        w.write_event(Event::End(BytesEnd::new("UnitDefinitions"))).map_err(err)?;
    }

    w.write_event(Event::Start(BytesStart::new("LogCategories"))).map_err(err)?;
    for (name, text) in CATEGORIES {
        let mut c = BytesStart::new("Category");
        c.push_attribute(("name", name));
        c.push_attribute(("description", text));
        w.write_event(Event::Empty(c)).map_err(err)?;
    }
    w.write_event(Event::End(BytesEnd::new("LogCategories"))).map_err(err)?;

    let mut de = BytesStart::new("DefaultExperiment");
    let (t0, t1, dt) = (real(info.start_time), real(info.stop_time), real(info.step_size));
    de.push_attribute(("startTime", t0.as_str()));
    de.push_attribute(("stopTime", t1.as_str()));
    de.push_attribute(("stepSize", dt.as_str()));
    w.write_event(Event::Empty(de)).map_err(err)?;

    w.write_event(Event::Start(BytesStart::new("ModelVariables"))).map_err(err)?;
    for v in &vars {
        let mut sv = BytesStart::new("ScalarVariable");
        let vr = v.value_reference.to_string();
        sv.push_attribute(("name", v.name.as_str()));
        sv.push_attribute(("valueReference", vr.as_str()));
        if !v.description.is_empty() {
            sv.push_attribute(("description", v.description.as_str()));
        }
        sv.push_attribute(("causality", v.causality.as_str()));
        sv.push_attribute(("variability", v.variability.as_str()));
        if let Some(i) = v.initial {
            // `initial` is forbidden on inputs and may not be spelled out where it is implied
            // differently; the combinations rules::legal lets through are all explicit-legal.
            sv.push_attribute(("initial", i.as_str()));
        }
        w.write_event(Event::Start(sv)).map_err(err)?;
        let mut ty = BytesStart::new(v.ty().to_string());
        if let Some(u) = v.unit {
            ty.push_attribute(("unit", u));
        }
        let (min, max) = (v.min.map(real), v.max.map(real));
        if v.ty() == Type::Real || v.ty() == Type::Integer {
            let fmt = |x: &String| {
                if v.ty() == Type::Integer {
                    format!("{}", x.parse::<f64>().unwrap_or(0.0) as i64)
                } else {
                    x.clone()
                }
            };
            if let Some(m) = &min {
                ty.push_attribute(("min", fmt(m).as_str()));
            }
            if let Some(m) = &max {
                ty.push_attribute(("max", fmt(m).as_str()));
            }
        }
        if let Some(s) = start_of(v, &default) {
            ty.push_attribute(("start", s.as_str()));
        }
        w.write_event(Event::Empty(ty)).map_err(err)?;
        w.write_event(Event::End(BytesEnd::new("ScalarVariable"))).map_err(err)?;
    }
    w.write_event(Event::End(BytesEnd::new("ModelVariables"))).map_err(err)?;

    // ModelStructure indices are 1-based positions in ModelVariables.
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    let initial_unknowns: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| rules::initial_unknown(v.causality, v.variability, v.initial))
        .map(|(i, _)| i + 1)
        .collect();
    w.write_event(Event::Start(BytesStart::new("ModelStructure"))).map_err(err)?;
    for (tag, list) in [("Outputs", &outputs), ("InitialUnknowns", &initial_unknowns)] {
        if list.is_empty() {
            continue;
        }
        w.write_event(Event::Start(BytesStart::new(tag))).map_err(err)?;
        for i in list.iter() {
            let mut u = BytesStart::new("Unknown");
            let s = i.to_string();
            u.push_attribute(("index", s.as_str()));
            w.write_event(Event::Empty(u)).map_err(err)?;
        }
        w.write_event(Event::End(BytesEnd::new(tag))).map_err(err)?;
    }
    w.write_event(Event::End(BytesEnd::new("ModelStructure"))).map_err(err)?;
    w.write_event(Event::End(BytesEnd::new("fmiModelDescription"))).map_err(err)?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(|e| e.to_string())?;
    xml.push('\n');
    Ok(xml)
}

fn escape(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
}

/// `documentation/index.html`: what each variable is, with its defaults.
pub fn documentation<M: Model>() -> Result<String, String> {
    let vars = table::<M>()?;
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
        "<p>FMI 2.0 co-simulation. Default experiment: {} s to {} s, step {} s. Variable communication steps: {}. FMU state get/set/serialize: yes.</p>\n",
        info.start_time, info.stop_time, info.step_size, if info.variable_step { "yes" } else { "no" }
    ));
    for (title, pick) in [
        ("Parameters", &[Causality::Parameter, Causality::CalculatedParameter][..]),
        ("Inputs", &[Causality::Input][..]),
        ("Outputs", &[Causality::Output][..]),
    ] {
        h.push_str(&format!("<h2>{title}</h2>\n<table><tr><th>name</th><th>type</th><th>unit</th><th>default</th><th>range</th><th>description</th></tr>\n"));
        for v in vars.iter().filter(|v| pick.contains(&v.causality)) {
            let range = escape(&v.range_text(real).unwrap_or_default());
            h.push_str(&format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                escape(&v.name),
                v.ty(),
                v.unit.unwrap_or(""),
                start_of(v, &default).map(|s| escape(&s)).unwrap_or_default(),
                range,
                escape(&v.description)
            ));
        }
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}
