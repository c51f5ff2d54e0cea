//! `modelDescription.xml` 3.0, generated from the same variable table as the FMI 2.0 one.
//!
//! The differences from 2.0 are the standard's: the variable's type is its element (`<Float64>`,
//! `<Int32>`, `<Boolean>`, `<String>`) with the attributes on it, a String's start is a `<Start>`
//! child, `<ModelStructure>` lists value references, the capability flags are spelled
//! `canGetAndSetFMUState`, and every FMU declares its independent variable: `time`, whose value
//! reference is one past the table's, so the table's references are the same in both versions.

use crate::spell;
use fmu_model::documentation::start_text;
use fmu_model::log::CATEGORIES;
use fmu_model::table::{self, real_text as real};
use fmu_model::{attribute_rules as rules, token, units, Causality, Model, Type};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

/// The instantiation token: a hash of the 3.0 description with the token left out (the same
/// scheme as the FMI 2.0 GUID, over this version's text).
pub fn token<M: Model>() -> Result<String, String> {
    Ok(token::of(&render::<M>("")?))
}

/// `modelDescription.xml` 3.0 of `M`.
pub fn model_description<M: Model>() -> Result<String, String> {
    render::<M>(&token::<M>()?)
}

/// `documentation/index.html` of the FMI 3.0 archive.
pub fn documentation<M: Model>() -> Result<String, String> {
    fmu_model::documentation::page::<M>("3.0", spell)
}

type W = Writer<Vec<u8>>;

fn err(e: std::io::Error) -> String {
    e.to_string()
}

fn empty(w: &mut W, tag: &str, attrs: &[(&str, &str)]) -> Result<(), String> {
    let mut e = BytesStart::new(tag);
    for a in attrs {
        e.push_attribute(*a);
    }
    w.write_event(Event::Empty(e)).map_err(err)
}

fn render<M: Model>(token: &str) -> Result<String, String> {
    let vars = table::checked::<M>()?;
    let info = M::INFO;
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).map_err(err)?;

    let mut root = BytesStart::new("fmiModelDescription");
    root.push_attribute(("fmiVersion", "3.0"));
    root.push_attribute(("modelName", info.name));
    root.push_attribute(("instantiationToken", token));
    root.push_attribute(("description", info.description));
    root.push_attribute(("author", info.author));
    root.push_attribute(("version", info.version));
    root.push_attribute(("generationTool", concat!("fmi3-export ", env!("CARGO_PKG_VERSION"))));
    root.push_attribute(("variableNamingConvention", "structured"));
    w.write_event(Event::Start(root)).map_err(err)?;

    empty(
        &mut w,
        "CoSimulation",
        &[
            ("modelIdentifier", info.identifier),
            ("canHandleVariableCommunicationStepSize", if info.variable_step { "true" } else { "false" }),
            ("canGetAndSetFMUState", "true"),
            ("canSerializeFMUState", "true"),
        ],
    )?;
    units_section(&mut w, &vars)?;
    w.write_event(Event::Start(BytesStart::new("LogCategories"))).map_err(err)?;
    for (name, text) in CATEGORIES {
        // The category texts name the FMI 2.0 statuses; this version's are fmi3*.
        let text = text.replace("fmi2", "fmi3");
        empty(&mut w, "Category", &[("name", name), ("description", &text)])?;
    }
    w.write_event(Event::End(BytesEnd::new("LogCategories"))).map_err(err)?;
    let (t0, t1, dt) = (real(info.start_time), real(info.stop_time), real(info.step_size));
    empty(&mut w, "DefaultExperiment", &[("startTime", &t0), ("stopTime", &t1), ("stepSize", &dt)])?;
    variables_section(&mut w, &vars)?;
    structure_section(&mut w, &vars)?;
    w.write_event(Event::End(BytesEnd::new("fmiModelDescription"))).map_err(err)?;
    let mut xml = String::from_utf8(w.into_inner()).map_err(|e| e.to_string())?;
    xml.push('\n');
    Ok(xml)
}

fn units_section<M>(w: &mut W, vars: &[fmu_model::Variable<M>]) -> Result<(), String> {
    // "s" for the independent variable `time`.
    let mut used: Vec<&str> = vars.iter().filter_map(|v| v.unit).chain(["s"]).collect();
    used.sort_unstable();
    used.dedup();
    w.write_event(Event::Start(BytesStart::new("UnitDefinitions"))).map_err(err)?;
    for u in used {
        let mut unit = BytesStart::new("Unit");
        unit.push_attribute(("name", u));
        w.write_event(Event::Start(unit)).map_err(err)?;
        let attrs = units::base_unit_attributes(u);
        let attrs: Vec<(&str, &str)> = attrs.iter().map(|(n, e)| (*n, e.as_str())).collect();
        empty(w, "BaseUnit", &attrs)?;
        w.write_event(Event::End(BytesEnd::new("Unit"))).map_err(err)?;
    }
    w.write_event(Event::End(BytesEnd::new("UnitDefinitions"))).map_err(err)
}

fn variables_section<M: Model>(w: &mut W, vars: &[fmu_model::Variable<M>]) -> Result<(), String> {
    let default = M::new();
    w.write_event(Event::Start(BytesStart::new("ModelVariables"))).map_err(err)?;
    let time_vr = vars.len().to_string();
    empty(
        w,
        "Float64",
        &[
            ("name", "time"),
            ("valueReference", &time_vr),
            ("description", "Simulation time"),
            ("causality", "independent"),
            ("variability", "continuous"),
            ("unit", "s"),
        ],
    )?;
    for v in vars {
        let vr = v.value_reference.to_string();
        let mut e = BytesStart::new(spell(v.ty()));
        e.push_attribute(("name", v.name.as_str()));
        e.push_attribute(("valueReference", vr.as_str()));
        if !v.description.is_empty() {
            e.push_attribute(("description", v.description.as_str()));
        }
        e.push_attribute(("causality", v.causality.as_str()));
        e.push_attribute(("variability", v.variability.as_str()));
        if let Some(i) = v.initial {
            e.push_attribute(("initial", i.as_str()));
        }
        if let Some(u) = v.unit {
            e.push_attribute(("unit", u));
        }
        let bound = |x: f64| if v.ty() == Type::Integer { format!("{}", x as i64) } else { real(x) };
        if matches!(v.ty(), Type::Real | Type::Integer) {
            if let Some(m) = v.min {
                e.push_attribute(("min", bound(m).as_str()));
            }
            if let Some(m) = v.max {
                e.push_attribute(("max", bound(m).as_str()));
            }
        }
        let start = start_text(v, &default);
        match (&start, v.ty()) {
            // A String's start is a child element (it could hold one value per array element).
            (Some(s), Type::String) => {
                w.write_event(Event::Start(e)).map_err(err)?;
                empty(w, "Start", &[("value", s)])?;
                w.write_event(Event::End(BytesEnd::new("String"))).map_err(err)?;
            }
            (Some(s), _) => {
                e.push_attribute(("start", s.as_str()));
                w.write_event(Event::Empty(e)).map_err(err)?;
            }
            (None, _) => w.write_event(Event::Empty(e)).map_err(err)?,
        }
    }
    w.write_event(Event::End(BytesEnd::new("ModelVariables"))).map_err(err)
}

/// `<ModelStructure>`: the outputs and the initial unknowns, by value reference, in table order.
fn structure_section<M>(w: &mut W, vars: &[fmu_model::Variable<M>]) -> Result<(), String> {
    w.write_event(Event::Start(BytesStart::new("ModelStructure"))).map_err(err)?;
    for v in vars.iter().filter(|v| v.causality == Causality::Output) {
        empty(w, "Output", &[("valueReference", &v.value_reference.to_string())])?;
    }
    for v in vars.iter().filter(|v| rules::initial_unknown(v.causality, v.variability, v.initial)) {
        empty(w, "InitialUnknown", &[("valueReference", &v.value_reference.to_string())])?;
    }
    w.write_event(Event::End(BytesEnd::new("ModelStructure"))).map_err(err)
}
