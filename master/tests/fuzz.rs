//! Property tests of the parsers that read other people's files: `modelDescription.xml` and
//! study files. Arbitrary input, and valid input with bytes cut, dropped or flipped, must give
//! `Ok` or a located error, never a panic. (`PROPTEST_CASES=100000` for a long run.)

use master::model_description::ModelDescription;
use master::study::Study;
use proptest::prelude::*;
use std::path::Path;

const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="1" unit="m"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/><Unknown index="4"/></Outputs></ModelStructure>
</fmiModelDescription>
"#;

const STUDY: &str = r#"
[experiment]
stop = 1.0
step = 0.01
algorithm = "jacobi"
[fmu.a]
path = "a.fmu"
[fmu.a.parameters]
k = 2.0
[connections]
"a.x" = "b.u"
[record]
variables = ["a.x"]
every = 2
[sweep]
mode = "product"
[sweep.values]
"a.k" = [1.0, 2.0]
"#;

fn mutate(base: &str, cut: usize, drop: usize, flip: usize, byte: u8) -> String {
    let mut b = base.as_bytes().to_vec();
    let n = b.len();
    if flip < n {
        b[flip] ^= byte;
    }
    if drop < b.len() {
        b.remove(drop);
    }
    b.truncate(cut.min(b.len()));
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #[test]
    fn model_description_parser_never_panics(text in ".{0,400}") {
        let _ = ModelDescription::parse(&text, Path::new("fuzz.xml"));
    }

    #[test]
    fn model_description_parser_survives_mutations(cut in 0usize..2000, drop in 0usize..2000, flip in 0usize..2000, byte in 1u8..=255) {
        let _ = ModelDescription::parse(&mutate(XML, cut, drop, flip, byte), Path::new("fuzz.xml"));
    }

    #[test]
    fn study_parser_never_panics(text in ".{0,400}") {
        let _ = Study::parse(&text, Path::new("fuzz.toml"));
    }

    #[test]
    fn study_parser_survives_mutations(cut in 0usize..400, drop in 0usize..400, flip in 0usize..400, byte in 1u8..=255) {
        let _ = Study::parse(&mutate(STUDY, cut, drop, flip, byte), Path::new("fuzz.toml"));
    }
}

#[test]
fn the_unmutated_inputs_parse() {
    // the mutation tests start from valid files, or they would test nothing but the error path
    assert!(Study::parse(STUDY, Path::new("s.toml")).is_ok());
    let md = ModelDescription::parse(XML, Path::new("m.xml"));
    assert!(md.is_ok(), "{:?}", md.err());
}
