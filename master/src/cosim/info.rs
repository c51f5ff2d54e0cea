//! `cosim info`: an FMU's variables, defaults, ranges and capabilities, as a table or JSON.

use super::{fail, quiet_on_closed_stdout};
use master::archive::Limits;
use master::model_description::{readable, Causality, ModelDescription, Value};
use std::path::PathBuf;

/// `cosim info`.
pub fn info(path: PathBuf, json: bool) -> u8 {
    quiet_on_closed_stdout();
    // Only the XML is needed: it is read from the archive without unpacking anything (an
    // archive that inflates to gigabytes costs nothing here) and no binary is loaded (a
    // library's constructors run on load, and `info` must be safe on an untrusted FMU).
    let md = master::archive::read_model_description(&path, &Limits::default())
        .and_then(|xml| ModelDescription::parse(&xml, &path));
    match md {
        Ok(md) if json => {
            println!("{}", serde_json::to_string_pretty(&info_json(&md)).unwrap_or_default());
            0
        }
        Ok(md) => {
            print_info(&md);
            0
        }
        Err(e) => fail(&e),
    }
}

/// A value as a person reads it: numbers through [`readable`], strings quoted.
fn shown(v: &Value) -> String {
    match v {
        Value::Real(x) => readable(*x),
        other => other.to_string(),
    }
}

fn opt_num(x: Option<f64>) -> String {
    x.map(readable).unwrap_or_else(|| "-".into())
}

const CATEGORIES: [Causality; 6] = [
    Causality::Parameter,
    Causality::CalculatedParameter,
    Causality::Input,
    Causality::Output,
    Causality::Local,
    Causality::Independent,
];

fn print_info(md: &ModelDescription) {
    println!("model:      {}", md.model_name);
    println!("FMI:        {}", md.fmi_version);
    println!("guid:       {}", md.guid);
    if let Some(t) = &md.generation_tool {
        println!("generator:  {t}");
    }
    if let Some(d) = &md.description {
        println!("about:      {d}");
    }
    if md.co_simulation.is_none() {
        println!("co-simulation: none (no <CoSimulation> element: cosim cannot run this FMU)");
    }
    if let Some(cs) = &md.co_simulation {
        println!("co-simulation: modelIdentifier {}", cs.model_identifier);
        for (n, v) in capabilities(md, cs) {
            println!("  {n} = {v}");
        }
    }
    if let Some(d) = &md.default_experiment {
        println!(
            "default experiment: start {} stop {} step {} tolerance {}",
            opt_num(d.start_time),
            opt_num(d.stop_time),
            opt_num(d.step_size),
            opt_num(d.tolerance)
        );
    }
    println!();
    println!(
        "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} description",
        "name", "causality", "variability", "type", "start", "min", "max", "unit"
    );
    for c in CATEGORIES {
        for v in md.variables.iter().filter(|v| v.causality == c) {
            println!(
                "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} {}",
                v.name,
                causality(v),
                v.variability.to_string(),
                v.type_name(md.is_fmi3()),
                v.start.as_ref().map(shown).unwrap_or_default(),
                v.min.map(shown_min).unwrap_or_default(),
                v.max.map(readable).unwrap_or_default(),
                v.unit.clone().unwrap_or_default(),
                v.description.clone().unwrap_or_default()
            );
        }
    }
    // Listed like the others, with why cosim leaves them alone in place of the description.
    for u in &md.unmoved {
        println!(
            "{:<32} {:<20} {:<11} {:<10} {:>14} {:>12} {:>12} {:<8} not moved by cosim: {}",
            u.name,
            u.causality.to_string(),
            u.variability.to_string(),
            u.ty,
            u.start.clone().unwrap_or_default(),
            "",
            "",
            "",
            u.reason
        );
    }
    for w in &md.warnings {
        println!("warning: {w}");
    }
}

/// The causality as the file writes it: FMI 3.0's `structuralParameter` is a parameter to the
/// master, but shown as such.
fn causality(v: &master::model_description::ScalarVariable) -> String {
    if v.structural {
        "structuralParameter".into()
    } else {
        v.causality.to_string()
    }
}

/// A lower bound for the table: `> 0` for `f64::MIN_POSITIVE`, how an exporter writes an open
/// bound at 0 (the XML has no open bounds), instead of 2.22507385851e-308.
fn shown_min(x: f64) -> String {
    if x == f64::MIN_POSITIVE {
        "> 0".into()
    } else {
        readable(x)
    }
}

/// The capability flags, spelled as the FMU's version spells them.
fn capabilities(
    md: &ModelDescription,
    cs: &master::model_description::CoSimulation,
) -> Vec<(&'static str, bool)> {
    if md.is_fmi3() {
        return vec![
            ("canHandleVariableCommunicationStepSize", cs.can_handle_variable_communication_step_size),
            ("canGetAndSetFMUState", cs.can_get_and_set_fmu_state),
            ("canSerializeFMUState", cs.can_serialize_fmu_state),
            ("canBeInstantiatedOnlyOncePerProcess", cs.can_be_instantiated_only_once_per_process),
            ("needsExecutionTool", cs.needs_execution_tool),
            ("providesDirectionalDerivatives", cs.provides_directional_derivative),
            ("hasEventMode", cs.has_event_mode),
            ("providesIntermediateUpdate", cs.provides_intermediate_update),
            ("mightReturnEarlyFromDoStep", cs.might_return_early),
        ];
    }
    vec![
        ("canHandleVariableCommunicationStepSize", cs.can_handle_variable_communication_step_size),
        ("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state),
        ("canSerializeFMUstate", cs.can_serialize_fmu_state),
        ("canBeInstantiatedOnlyOncePerProcess", cs.can_be_instantiated_only_once_per_process),
        ("canInterpolateInputs", cs.can_interpolate_inputs),
        ("needsExecutionTool", cs.needs_execution_tool),
        ("providesDirectionalDerivative", cs.provides_directional_derivative),
    ]
}

/// `cosim info --json`: the same facts as the table, numbers as JSON numbers (null when absent
/// or not finite), start values in their own type.
fn info_json(md: &ModelDescription) -> serde_json::Value {
    use serde_json::json;
    let num = |x: Option<f64>| x.filter(|x| x.is_finite()).map_or(serde_json::Value::Null, |x| json!(x));
    let start = |v: &Option<Value>| match v {
        None => serde_json::Value::Null,
        Some(Value::Real(x)) => num(Some(*x)),
        Some(Value::Integer(i)) => json!(i),
        Some(Value::Boolean(b)) => json!(b),
        Some(Value::String(s)) => json!(s),
    };
    let variables: Vec<serde_json::Value> = CATEGORIES
        .iter()
        .flat_map(|c| md.variables.iter().filter(move |v| v.causality == *c))
        .map(|v| {
            json!({
                "name": v.name,
                "valueReference": v.value_reference,
                "causality": causality(v),
                "variability": v.variability.to_string(),
                "initial": v.initial().map(|i| i.to_string()),
                "type": v.type_name(md.is_fmi3()),
                "array": v.element.as_ref().map(|e| json!({"name": e.array, "offset": e.offset, "length": e.len})),
                "start": start(&v.start),
                "min": num(v.min),
                "max": num(v.max),
                "unit": v.unit,
                "description": v.description,
            })
        })
        .collect();
    let de = md.default_experiment.as_ref();
    json!({
        "model": md.model_name,
        "fmiVersion": md.fmi_version,
        "guid": md.guid,
        "generationTool": md.generation_tool,
        "description": md.description,
        "coSimulation": md.co_simulation.as_ref().map(|cs| {
            let mut m = serde_json::Map::new();
            m.insert("modelIdentifier".into(), json!(cs.model_identifier));
            for (n, v) in capabilities(md, cs) {
                m.insert(n.into(), json!(v));
            }
            serde_json::Value::Object(m)
        }),
        "defaultExperiment": de.map(|d| json!({
            "startTime": num(d.start_time),
            "stopTime": num(d.stop_time),
            "stepSize": num(d.step_size),
            "tolerance": num(d.tolerance),
        })),
        "variables": variables,
        "warnings": md.warnings,
        "unmoved": md.unmoved.iter().map(|u| json!({
            "name": u.name,
            "valueReference": u.value_reference,
            "causality": u.causality.to_string(),
            "variability": u.variability.to_string(),
            "type": u.ty,
            "start": u.start,
            "description": u.description,
            "reason": u.reason,
        })).collect::<Vec<_>>(),
    })
}
