//! `modelDescription.xml` 2.0, generated from the variable table.

use fmu_model::documentation::start_text;
use fmu_model::log::CATEGORIES;
use fmu_model::table::{self, real_text as real};
use fmu_model::{attribute_rules as rules, token, units, Causality, Model, Type, Variable};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

/// The GUID: a hash of the whole description (with the GUID left out), so any change of the
/// interface, a default or a capability gives a new one.
pub fn guid<M: Model>() -> Result<String, String> {
    Ok(token::of(&render::<M>("")?))
}

/// `modelDescription.xml` of `M`, schema-valid for FMI 2.0 co-simulation.
pub fn model_description<M: Model>() -> Result<String, String> {
    render::<M>(&guid::<M>()?)
}

type W = Writer<Vec<u8>>;

fn err(e: std::io::Error) -> String {
    e.to_string()
}

fn start(w: &mut W, tag: &str) -> Result<(), String> {
    w.write_event(Event::Start(BytesStart::new(tag))).map_err(err)
}

fn end(w: &mut W, tag: &str) -> Result<(), String> {
    w.write_event(Event::End(BytesEnd::new(tag))).map_err(err)
}

fn render<M: Model>(guid: &str) -> Result<String, String> {
    let vars = table::checked::<M>()?;
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).map_err(err)?;
    header::<M>(&mut w, guid)?;
    units_section(&mut w, &vars)?;
    categories_section(&mut w)?;
    let info = M::INFO;
    let mut de = BytesStart::new("DefaultExperiment");
    let (t0, t1, dt) = (real(info.start_time), real(info.stop_time), real(info.step_size));
    de.push_attribute(("startTime", t0.as_str()));
    de.push_attribute(("stopTime", t1.as_str()));
    de.push_attribute(("stepSize", dt.as_str()));
    w.write_event(Event::Empty(de)).map_err(err)?;
    let default = M::new();
    start(&mut w, "ModelVariables")?;
    for v in &vars {
        scalar_variable(&mut w, v, &default)?;
    }
    end(&mut w, "ModelVariables")?;
    structure_section(&mut w, &vars)?;
    end(&mut w, "fmiModelDescription")?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(|e| e.to_string())?;
    xml.push('\n');
    Ok(xml)
}

/// The root element's start with the model's identity, and its co-simulation capabilities.
fn header<M: Model>(w: &mut W, guid: &str) -> Result<(), String> {
    let info = M::INFO;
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
    w.write_event(Event::Empty(cs)).map_err(err)
}

/// `<UnitDefinitions>` of the units the table uses, left out when it uses none.
fn units_section<M>(w: &mut W, vars: &[Variable<M>]) -> Result<(), String> {
    let mut used: Vec<&str> = vars.iter().filter_map(|v| v.unit).collect();
    used.sort_unstable();
    used.dedup();
    if used.is_empty() {
        return Ok(());
    }
    start(w, "UnitDefinitions")?;
    for u in used {
        let mut unit = BytesStart::new("Unit");
        unit.push_attribute(("name", u));
        w.write_event(Event::Start(unit)).map_err(err)?;
        let mut base = BytesStart::new("BaseUnit");
        for (name, e) in units::base_unit_attributes(u) {
            base.push_attribute((name, e.as_str()));
        }
        w.write_event(Event::Empty(base)).map_err(err)?;
        end(w, "Unit")?;
    }
    end(w, "UnitDefinitions")
}

fn categories_section(w: &mut W) -> Result<(), String> {
    start(w, "LogCategories")?;
    for (name, text) in CATEGORIES {
        let mut c = BytesStart::new("Category");
        c.push_attribute(("name", name));
        c.push_attribute(("description", text));
        w.write_event(Event::Empty(c)).map_err(err)?;
    }
    end(w, "LogCategories")
}

/// One `<ScalarVariable>` with its type element; `default` gives the start values.
fn scalar_variable<M: Model>(w: &mut W, v: &Variable<M>, default: &M) -> Result<(), String> {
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
    if let Some(s) = start_text(v, default) {
        ty.push_attribute(("start", s.as_str()));
    }
    w.write_event(Event::Empty(ty)).map_err(err)?;
    end(w, "ScalarVariable")
}

/// `<ModelStructure>`: the outputs and the initial unknowns, each list left out when empty.
fn structure_section<M>(w: &mut W, vars: &[Variable<M>]) -> Result<(), String> {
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
    start(w, "ModelStructure")?;
    for (tag, list) in [("Outputs", &outputs), ("InitialUnknowns", &initial_unknowns)] {
        if list.is_empty() {
            continue;
        }
        start(w, tag)?;
        for i in list.iter() {
            let mut u = BytesStart::new("Unknown");
            let s = i.to_string();
            u.push_attribute(("index", s.as_str()));
            w.write_event(Event::Empty(u)).map_err(err)?;
        }
        end(w, tag)?;
    }
    end(w, "ModelStructure")
}

/// `documentation/index.html` of the FMI 2.0 archive.
pub fn documentation<M: Model>() -> Result<String, String> {
    fmu_model::documentation::page::<M>("2.0", Type::as_str)
}
