//! modelDescription.xml parsing: typed values, defaults, tolerance of vendor attributes.

use master::model_description::{Causality, Initial, ModelDescription, Value, VarType, Variability};
use std::path::Path;

const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" fmiVersion="2.0"
    modelName="m" guid="{g}" vendorTool:extra="1" acmeFlavour="strawberry">
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true" acmeTurbo="yes"/>
  <UnitDefinitions><Unit name="rad/s"/></UnitDefinitions>
  <TypeDefinitions><SimpleType name="Speed"><Real unit="rad/s"/></SimpleType></TypeDefinitions>
  <LogCategories><Category name="logStatusError"/></LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="1e-3"/>
  <ModelVariables>
    <ScalarVariable name="w" valueReference="1" causality="output"><Real declaredType="Speed"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="1" causality="parameter" variability="fixed"><Integer start="-3"/></ScalarVariable>
    <ScalarVariable name="b" valueReference="2" causality="input"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="s" valueReference="3" causality="parameter" variability="fixed"><String start="a &amp; b"/></ScalarVariable>
    <ScalarVariable name="p" valueReference="4" causality="parameter" variability="tunable"><Real start="INF"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>"#;

#[test]
fn parses_types_defaults_and_warns_about_unknown_attributes() {
    let md = ModelDescription::parse(XML, Path::new("m.fmu")).unwrap();
    assert_eq!(md.guid, "{g}");
    let cs = md.co_simulation.as_ref().unwrap();
    assert!(cs.can_handle_variable_communication_step_size);
    assert_eq!(md.default_experiment.as_ref().unwrap().step_size, Some(1e-3));
    let w = md.variable("w").unwrap();
    assert_eq!(
        (w.ty, w.causality, w.initial()),
        (VarType::Real, Causality::Output, Some(Initial::Calculated))
    );
    assert_eq!(w.unit.as_deref(), Some("rad/s"));
    assert_eq!(md.variable("n").unwrap().start, Some(Value::Integer(-3)));
    let b = md.variable("b").unwrap();
    // No variability on a Boolean: taken as discrete, with a warning.
    assert_eq!(b.variability, Variability::Discrete);
    assert_eq!(b.start, Some(Value::Boolean(true)));
    assert_eq!(md.variable("s").unwrap().start, Some(Value::String("a & b".into())));
    assert_eq!(md.variable("p").unwrap().start, Some(Value::Real(f64::INFINITY)));
    assert_eq!(md.log_categories, vec!["logStatusError"]);
    let w = md.warnings.join("\n");
    assert!(w.contains("`acmeFlavour`") && w.contains("`acmeTurbo`"), "{w}");
    assert!(!w.contains("vendorTool:extra"), "namespaced attributes are XML's business: {w}");
    // Same value reference for a Real and an Integer is legal (per base type).
    assert!(md.lint().iter().all(|l| !l.contains("value reference")), "{:?}", md.lint());
}

#[test]
fn structural_errors_name_the_line() {
    let bad = XML.replace(r#"<ScalarVariable name="n" valueReference="1""#, r#"<ScalarVariable name="n""#);
    let e = ModelDescription::parse(&bad, Path::new("m.fmu")).unwrap_err().to_string();
    assert!(e.contains("modelDescription.xml:11") && e.contains("no `valueReference`"), "{e}");
    let fmi4 = XML.replace(r#"fmiVersion="2.0""#, r#"fmiVersion="4.0""#);
    let e = ModelDescription::parse(&fmi4, Path::new("m.fmu")).unwrap_err().to_string();
    assert!(e.contains("only FMI 2.0 and 3.0"), "{e}");
    // An FMI 2.0 file relabelled 3.0 lacks 3.0's token.
    let fmi3 = XML.replace(r#"fmiVersion="2.0""#, r#"fmiVersion="3.0""#);
    let e = ModelDescription::parse(&fmi3, Path::new("m.fmu")).unwrap_err().to_string();
    assert!(e.contains("missing attribute `instantiationToken`"), "{e}");
    let dup = XML.replace(r#"name="p""#, r#"name="w""#);
    let e = ModelDescription::parse(&dup, Path::new("m.fmu")).unwrap_err().to_string();
    assert!(e.contains("declared twice"), "{e}");
    let e = ModelDescription::parse("<a><b></a>", Path::new("m.fmu")).unwrap_err().to_string();
    assert!(e.contains("not well-formed") || e.contains("root element"), "{e}");
}

#[test]
fn lint_finds_standard_violations() {
    let bad = XML.replace(r#"<Unknown index="1"/>"#, "").replace(r#"<Integer start="-3"/>"#, "<Integer/>");
    let md = ModelDescription::parse(&bad, Path::new("m.fmu")).unwrap();
    let lint = md.lint().join("\n");
    assert!(lint.contains("ModelStructure/Outputs"), "{lint}");
    assert!(lint.contains("`n`: start value required"), "{lint}");
}
