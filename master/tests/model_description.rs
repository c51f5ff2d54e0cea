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

/// FMI 3.0 types and arrays: a fixed and a parameter-sized dimension (the parameter declared
/// after the array), every numeric type's C type, and what is listed but not moved.
const XML3: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="a" instantiationToken="{t}">
  <CoSimulation modelIdentifier="a"/>
  <ModelVariables>
    <Float64 name="A" valueReference="10" causality="parameter" variability="tunable" start="1 2 3 4 5 6">
      <Dimension start="2"/>
      <Dimension valueReference="2"/>
    </Float64>
    <UInt64 name="n" valueReference="2" causality="structuralParameter" variability="fixed" start="3"/>
    <Float32 name="f" valueReference="3" causality="input" start="0.1"/>
    <Int8 name="i8" valueReference="4" causality="input" start="-128"/>
    <UInt16 name="u16" valueReference="5" causality="output"/>
    <Int64 name="i64" valueReference="6" causality="input" start="-7"/>
    <Boolean name="b" valueReference="7" causality="output">
      <Dimension start="2"/>
    </Boolean>
    <Enumeration name="e" valueReference="8" causality="input" start="2"/>
    <Binary name="bin" valueReference="9" causality="input"><Start value="666f6f"/></Binary>
    <String name="s" valueReference="11" causality="parameter" variability="fixed" start="x">
      <Dimension start="2"/>
    </String>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5"/>
    <Output valueReference="7"/>
  </ModelStructure>
</fmiModelDescription>"#;

#[test]
fn fmi3_arrays_are_listed_element_by_element_with_their_types() {
    use master::model_description::Native;
    let md = ModelDescription::parse(XML3, Path::new("a.fmu")).unwrap();
    // A is 2 x n with n = 3 from the start of the parameter declared after it, row-major.
    let a: Vec<(&str, Option<&Value>)> = md
        .variables
        .iter()
        .filter(|v| v.element.as_ref().is_some_and(|e| e.array == "A"))
        .map(|v| (v.name.as_str(), v.start.as_ref()))
        .collect();
    assert_eq!(a.len(), 6);
    assert_eq!(a[0], ("A[1,1]", Some(&Value::Real(1.0))));
    assert_eq!(a[2], ("A[1,3]", Some(&Value::Real(3.0))));
    assert_eq!(a[3], ("A[2,1]", Some(&Value::Real(4.0))));
    let a23 = md.variable("A[2,3]").unwrap();
    assert_eq!((a23.value_reference, a23.offset(), a23.element.as_ref().unwrap().len), (10, 5, 6));
    let n = md.variable("n").unwrap();
    assert!(n.structural && n.causality == Causality::Parameter);
    assert_eq!(
        (n.native, n.ty, n.start.clone()),
        (Native::UInt64, VarType::Integer, Some(Value::Integer(3)))
    );
    let f = md.variable("f").unwrap();
    assert_eq!((f.native, f.ty, f.variability), (Native::Float32, VarType::Real, Variability::Continuous));
    assert_eq!(md.variable("i8").unwrap().start, Some(Value::Integer(-128)));
    assert_eq!(md.variable("i64").unwrap().native, Native::Int64);
    let e = md.variable("e").unwrap();
    assert_eq!((e.ty, e.native, e.type_name(true)), (VarType::Enumeration, Native::Int64, "Enumeration"));
    assert_eq!(md.variable("u16").unwrap().type_name(true), "UInt16");
    assert_eq!(md.variable("b[2]").unwrap().ty, VarType::Boolean);
    // Outputs are every element of an array output, by index.
    let outputs: Vec<&str> =
        md.structure_outputs.iter().map(|&i| md.variables[i - 1].name.as_str()).collect();
    assert_eq!(outputs, ["u16", "b[1]", "b[2]"]);
    assert!(
        md.lint().iter().all(|l| !l.contains("ModelStructure") && !l.contains("share")),
        "{:?}",
        md.lint()
    );
    // Binary and the String array are listed, not moved, with the reason.
    let unmoved: Vec<(&str, &str)> = md.unmoved.iter().map(|u| (u.name.as_str(), u.ty.as_str())).collect();
    assert_eq!(unmoved, [("bin", "Binary"), ("s", "String")]);
    assert_eq!(md.unmoved[0].start.as_deref(), Some("666f6f"));
    assert!(md.unmoved[1].reason.contains("array of Strings"));
    assert!(md.variable("bin").is_none() && md.variable("s[1]").is_none());
}

#[test]
fn fmi3_bad_arrays_and_integers_are_errors_naming_the_variable() {
    let parse = |xml: String| ModelDescription::parse(&xml, Path::new("a.fmu")).unwrap_err().to_string();
    let e = parse(XML3.replace(r#"start="1 2 3 4 5 6""#, r#"start="1 2 3""#));
    assert!(e.contains("array `A` has 6 values") && e.contains("gives 3"), "{e}");
    let e = parse(XML3.replace(r#"<Dimension valueReference="2"/>"#, r#"<Dimension valueReference="99"/>"#));
    assert!(e.contains("array `A`") && e.contains("value reference 99"), "{e}");
    let e = parse(XML3.replace(r#"start="-128""#, r#"start="-129""#));
    assert!(e.contains("`i8`") && e.contains("range of Int8"), "{e}");
    let e = parse(XML3.replace(r#"start="-7""#, r#"start="-9000000000""#));
    assert!(e.contains("`i64`") && e.contains("32 bits"), "{e}");
}
