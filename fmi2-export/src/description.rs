//! `modelDescription.xml` 2.0, generated from the variable table.

use fmu_model::documentation::start_text;
use fmu_model::log::CATEGORIES;
use fmu_model::table::{self, real_text as real};
use fmu_model::{attribute_rules as rules, token, units, Causality, Model, Type};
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

fn render<M: Model>(guid: &str) -> Result<String, String> {
    let vars = table::checked::<M>()?;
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
            let mut unit = BytesStart::new("Unit");
            unit.push_attribute(("name", u));
            w.write_event(Event::Start(unit)).map_err(err)?;
            let mut base = BytesStart::new("BaseUnit");
            for (name, e) in units::base_unit_attributes(u) {
                base.push_attribute((name, e.as_str()));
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
        if let Some(s) = start_text(v, &default) {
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

/// `documentation/index.html` of the FMI 2.0 archive.
pub fn documentation<M: Model>() -> Result<String, String> {
    fmu_model::documentation::page::<M>("2.0", Type::as_str)
}
