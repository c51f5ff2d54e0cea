//! `modelDescription.xml` (FMI 2.0, and FMI 3.0 through its module `fmi3`) parsed with quick-xml into typed
//! structs.
//!
//! Structural errors (not well-formed XML, missing `guid`, a variable without a type) are
//! errors; attributes this parser does not know (vendor extensions, or typos) are collected
//! as warnings so that an FMU from a lenient exporter still loads.
//!
//! Elements are recognised by their whole path from the root, never by their parent alone: a
//! `<ModelVariables>` inside `<VendorAnnotations>` is the vendor's business and adds nothing.
//! Elements the schema allows once (the root, `<CoSimulation>`, `<ModelVariables>`, ...) are
//! refused when repeated, rather than the second silently replacing the first.

use crate::error::{Error, Result};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::Path;

mod fmi3;
mod native;
pub use native::Native;

/// The type element of a variable (`<Real>`, ... in FMI 2.0; FMI 3.0's numeric types map onto
/// the four it is accessed through, see [`Native`]).
#[allow(missing_docs)] // the variants are the type elements
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

/// The `fmi2Get*`/`fmi2Set*` family a type is accessed through, and a value of one: fmi2-abi's,
/// the types the exporter uses too.
pub use fmi2_abi::{BaseType, Value};

impl VarType {
    /// The access family of this type (Enumeration is an Integer).
    pub fn base(self) -> BaseType {
        match self {
            VarType::Real => BaseType::Real,
            VarType::Integer | VarType::Enumeration => BaseType::Integer,
            VarType::Boolean => BaseType::Boolean,
            VarType::String => BaseType::String,
        }
    }
}

impl VarType {
    /// The type's name in the FMU's version: FMI 3.0 says Float64 and Int32.
    pub fn spelled(self, fmi3: bool) -> &'static str {
        match (self, fmi3) {
            (VarType::Real, false) => "Real",
            (VarType::Real, true) => "Float64",
            (VarType::Integer, false) => "Integer",
            (VarType::Integer, true) => "Int32",
            (VarType::Boolean, _) => "Boolean",
            (VarType::String, _) => "String",
            (VarType::Enumeration, _) => "Enumeration",
        }
    }
}

impl fmt::Display for VarType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        })
    }
}

pub use fmi2_abi::{rules, Causality, Initial, Phase, Variability};

/// One variable of the model description (FMI 3.0 variables come in as FMI 2.0-like ones).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// The variable's name, unique in the model.
    pub name: String,
    /// The value reference the FMU's functions take.
    pub value_reference: u32,
    /// Its `description` attribute.
    pub description: Option<String>,
    /// Its causality.
    pub causality: Causality,
    /// Its variability.
    pub variability: Variability,
    /// As written in the file; see [`ScalarVariable::initial`] for the effective one.
    pub initial_attr: Option<Initial>,
    /// Its type element.
    pub ty: VarType,
    /// The `start` value, parsed to its type.
    pub start: Option<Value>,
    /// The unit, from the variable or its declared type.
    pub unit: Option<String>,
    /// The `declaredType` attribute: a TypeDefinitions name.
    pub declared_type: Option<String>,
    /// `min` and `max` of a Real, Integer or Enumeration, from the variable or its declared type.
    pub min: Option<f64>,
    /// The upper bound (see `min`).
    pub max: Option<f64>,
    /// 1-based position in ModelVariables (what ModelStructure refers to).
    pub index: usize,
    /// The C type of its values, which picks its Get/Set function.
    pub native: Native,
    /// Set when the variable is one element of an FMI 3.0 array (which is listed element by
    /// element, `y[1]`, `y[2]`, ...).
    pub element: Option<Element>,
    /// An FMI 3.0 `structuralParameter` (its causality here is `parameter`): it can change only
    /// in Configuration Mode, which this master does not enter.
    pub structural: bool,
}

/// Where an element sits in its FMI 3.0 array: the array's values are got and set all at once
/// (one value reference), in row-major order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Element {
    /// The array's name (`A` for `A[2,1]`).
    pub array: String,
    /// 0-based position in the array's values.
    pub offset: usize,
    /// The number of values of the array (the product of its dimensions).
    pub len: usize,
}

/// An FMI 3.0 variable this master lists but does not move (a Binary, a Clock, an array of
/// Strings): it cannot be connected, set nor recorded, and saying so names it.
#[derive(Debug, Clone, PartialEq)]
pub struct Unmoved {
    /// The variable's name.
    pub name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// The type element (`Binary`).
    pub ty: String,
    /// Its causality.
    pub causality: Causality,
    /// Its variability.
    pub variability: Variability,
    /// Its `description` attribute.
    pub description: Option<String>,
    /// The start value's text, as written.
    pub start: Option<String>,
    /// Why it is not moved.
    pub reason: String,
}

impl ScalarVariable {
    /// The position in its array's values (0 for a scalar).
    pub fn offset(&self) -> usize {
        self.element.as_ref().map_or(0, |e| e.offset)
    }

    /// The effective `initial` (FMI 2.0 section 2.2.7, the default table).
    pub fn initial(&self) -> Option<Initial> {
        rules::effective_initial(self.causality, self.variability, self.initial_attr)
    }

    /// May be set in `phase` ([`rules::settable_in`], the rule the exporter applies too).
    pub(crate) fn settable_in(&self, phase: Phase) -> bool {
        rules::settable_in(phase, self.causality, self.variability, self.initial_attr)
    }

    /// The type as the FMU's version names it (`Real`, or FMI 3.0's `UInt8`, `Enumeration`).
    pub fn type_name(&self, fmi3: bool) -> &'static str {
        match (fmi3, self.ty) {
            (true, VarType::Enumeration) => "Enumeration",
            (true, _) => self.native.name(),
            (false, ty) => ty.spelled(false),
        }
    }

    /// May be set between instantiation and the end of initialization.
    pub(crate) fn settable_before_init(&self) -> bool {
        self.settable_in(Phase::InitializationMode)
    }

    /// May be set while stepping (inputs and tunable parameters).
    pub(crate) fn settable_while_stepping(&self) -> bool {
        self.settable_in(Phase::StepComplete)
    }
}

#[cfg(test)]
mod version_tests {
    use super::*;
    use fmi3_abi::rules as rules3;

    /// The master asks FMI 2.0's set rules for FMI 3.0 variables too: for the two phases it
    /// sets in (before the end of initialization, and while stepping) FMI 3.0's table gives the
    /// same answer for every causality, variability and initial.
    #[test]
    fn fmi3_set_rules_agree_with_fmi2_where_the_master_sets() {
        let initials = [None, Some(Initial::Exact), Some(Initial::Approx), Some(Initial::Calculated)];
        let mut settable = 0;
        for &c in Causality::ALL {
            for &v in Variability::ALL {
                for i in initials {
                    let (init2, init3) = (
                        rules::settable_in(Phase::InitializationMode, c, v, i),
                        rules3::settable_in(rules3::Phase::InitializationMode, c, v, i),
                    );
                    assert_eq!(init2, init3, "{c} {v} {i:?} before the end of initialization");
                    let step2 = rules::settable_in(Phase::StepComplete, c, v, i);
                    let step3 = rules3::settable_in(rules3::Phase::StepMode, c, v, i);
                    assert_eq!(step2, step3, "{c} {v} {i:?} while stepping");
                    settable += init2 as usize + step2 as usize;
                }
            }
        }
        assert!(settable > 10);
    }
}

/// The `<CoSimulation>` element.
#[allow(missing_docs)] // the fields are its attributes of the same name, in snake case
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
    /// FMI 3.0: `hasEventMode`.
    pub has_event_mode: bool,
    /// FMI 3.0: `providesIntermediateUpdate`.
    pub provides_intermediate_update: bool,
    /// FMI 3.0: `mightReturnEarlyFromDoStep`.
    pub might_return_early: bool,
}

/// The `<DefaultExperiment>` element: what the FMU suggests for a run.
#[allow(missing_docs)] // the fields are its attributes of the same name, in snake case
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// A parsed `modelDescription.xml` (FMI 2.0 or 3.0), with the checks the master relies on done.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`, e.g. "2.0" or "3.0".
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid` (FMI 3.0: `instantiationToken`), passed to instantiation.
    pub guid: String,
    /// `description`.
    pub description: Option<String>,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// `variableNamingConvention`.
    pub variable_naming_convention: Option<String>,
    /// The co-simulation interface (`None`: the FMU cannot be co-simulated).
    pub co_simulation: Option<CoSimulation>,
    /// Whether it also has a model-exchange interface.
    pub has_model_exchange: bool,
    /// Names from UnitDefinitions.
    pub unit_names: Vec<String>,
    /// Names from LogCategories.
    pub log_categories: Vec<String>,
    /// The `<DefaultExperiment>`, if any.
    pub default_experiment: Option<DefaultExperiment>,
    /// The variables, in file order (the 1-based indices of ModelStructure refer to it).
    pub variables: Vec<ScalarVariable>,
    /// 1-based indices from ModelStructure/Outputs.
    pub structure_outputs: Vec<usize>,
    /// Unknown attributes and other tolerated oddities.
    pub warnings: Vec<String>,
    /// FMI 3.0 variables this master does not move (Binary, Clock, String arrays).
    pub unmoved: Vec<Unmoved>,
    by_name: HashMap<String, usize>,
    /// For each variable, the index of the first variable of its alias set (see
    /// [`ModelDescription::alias_base`]).
    alias_base: Vec<usize>,
}

impl ModelDescription {
    /// Whether the file is FMI 3.0 (else 2.0).
    pub fn is_fmi3(&self) -> bool {
        self.fmi_version.starts_with("3.")
    }

    /// The variable named `name`.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.by_name.get(name).map(|&i| &self.variables[i])
    }

    /// The variables of causality output.
    pub fn outputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables.iter().filter(|v| v.causality == Causality::Output)
    }

    /// The variables' names, in file order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.variables.iter().map(|v| v.name.as_str())
    }

    /// The variable that stands for the alias set of variable `index` (0-based in
    /// `variables`): the first declared variable with the same base type and value reference,
    /// `index` itself when it has no alias. FMI 2.0 (section 2.2.7) lets variables share a value
    /// reference, and then they are one value under several names: a rule such as "an input
    /// is fed once" must be checked on this index, not on the name.
    pub fn alias_base(&self, index: usize) -> usize {
        self.alias_base.get(index).copied().unwrap_or(index)
    }

    /// Parses the text of a `modelDescription.xml`; `path` is used in messages only.
    pub fn parse(xml: &str, path: &Path) -> Result<ModelDescription> {
        Parser::new(xml, path).run()
    }

    /// Standard conformance problems that do not stop a load (for `cosim check`).
    pub fn lint(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(cs) = &self.co_simulation {
            let id = &cs.model_identifier;
            let c_name = id.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !c_name {
                out.push(format!("modelIdentifier `{id}` is not a C identifier (FMI 2.0 asks for one)"));
            }
        }
        // Alias sets: variables of one base type sharing a value reference (the elements of
        // an array share one too, each at its own offset).
        let mut sets: BTreeMap<(BaseType, u32, usize), Vec<&ScalarVariable>> = BTreeMap::new();
        for v in &self.variables {
            sets.entry((v.ty.base(), v.value_reference, v.offset())).or_default().push(v);
        }
        for ((_, vr, _), set) in sets.iter().filter(|(_, s)| s.len() > 1) {
            alias_problems(*vr, set, &mut out);
        }
        for v in &self.variables {
            if !rules::legal(v.causality, v.variability, v.initial_attr) {
                out.push(format!(
                    "variable `{}`: causality {} with variability {} and initial {} is not allowed",
                    v.name,
                    v.causality,
                    v.variability,
                    v.initial().map(|i| i.to_string()).unwrap_or("(none)".into())
                ));
            }
            if !rules::variability_fits(v.ty.base(), v.variability) {
                out.push(format!(
                    "variable `{}`: a {} variable cannot be continuous (state variability)",
                    v.name, v.ty
                ));
            }
            if rules::requires_start(v.causality, v.variability, v.initial_attr) && v.start.is_none() {
                out.push(format!("variable `{}`: start value required", v.name));
            }
            if !rules::may_carry_start(v.causality, v.variability, v.initial_attr) && v.start.is_some() {
                let what =
                    if v.causality == Causality::Independent { "the independent" } else { "a calculated" };
                out.push(format!("variable `{}`: {what} variable must not have a start value", v.name));
            }
            if let Some(u) = &v.unit {
                if !self.unit_names.iter().any(|n| n == u) {
                    out.push(format!("variable `{}`: unit `{u}` is not declared in UnitDefinitions", v.name));
                }
            }
        }
        let mut declared: Vec<usize> =
            self.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.index).collect();
        let mut listed = self.structure_outputs.clone();
        declared.sort_unstable();
        listed.sort_unstable();
        if declared != listed {
            out.push(format!(
                "ModelStructure/Outputs lists indices {listed:?} but the outputs are at {declared:?}"
            ));
        }
        out
    }
}

/// FMI 2.0 section 2.2.7 on alias variables (the same value reference and base type): they
/// are one value, so they must have the same type and unit, at most one of them can be set
/// (input or parameter), at most one non-constant one may give a start value (FMI Library
/// refuses the file otherwise), and constants are not aliased to variables (nor to constants
/// of another value).
fn alias_problems(vr: u32, set: &[&ScalarVariable], out: &mut Vec<String>) {
    let list = |vs: &mut dyn Iterator<Item = &&ScalarVariable>| {
        vs.map(|v| format!("`{}`", v.name)).collect::<Vec<_>>().join(", ")
    };
    let first = set[0];
    if set.iter().any(|v| v.ty != first.ty) {
        let types: Vec<String> = set.iter().map(|v| format!("`{}` {}", v.name, v.ty)).collect();
        out.push(format!("aliases of value reference {vr} differ in type: {}", types.join(", ")));
    }
    if set.iter().any(|v| v.unit != first.unit) {
        let units: Vec<String> = set
            .iter()
            .map(|v| format!("`{}` in {}", v.name, v.unit.as_deref().unwrap_or("(no unit)")))
            .collect();
        out.push(format!("aliases of value reference {vr} differ in unit: {}", units.join(", ")));
    }
    let settable = |v: &&&ScalarVariable| rules::set_from_outside(v.causality);
    if set.iter().filter(settable).count() > 1 {
        out.push(format!(
            "{} share value reference {vr} and are all inputs or parameters: at most one variable of an alias set can be set",
            list(&mut set.iter().filter(settable))
        ));
    }
    let constant = |v: &&&ScalarVariable| v.variability == Variability::Constant;
    let n_constant = set.iter().filter(constant).count();
    if n_constant > 0 && n_constant < set.len() {
        out.push(format!(
            "value reference {vr} is shared by constants ({}) and variables that are not constant",
            list(&mut set.iter().filter(constant))
        ));
    }
    let with_start = |v: &&&ScalarVariable| v.start.is_some() && v.variability != Variability::Constant;
    if set.iter().filter(with_start).count() > 1 {
        out.push(format!(
            "{} share value reference {vr} and all have a start value: at most one alias may have one",
            list(&mut set.iter().filter(with_start))
        ));
    }
    let mut starts = set.iter().filter(constant).filter_map(|v| v.start.as_ref());
    if let Some(s0) = starts.next() {
        if starts.any(|s| s != s0) {
            out.push(format!("constant aliases of value reference {vr} have different start values"));
        }
    }
}

/// Elements the schema allows at most once, under the root or under `<ModelStructure>`.
const UNIQUE: &[&str] = &[
    "CoSimulation",
    "ModelExchange",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
    "Outputs",
    "Derivatives",
    "InitialUnknowns",
];
const ROOT_CHILDREN: &[&str] = &[
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
    // FMI 3.0
    "ScheduledExecution",
    "Annotations",
];
const ROOT: &str = "fmiModelDescription";

struct Parser<'a> {
    xml: &'a str,
    path: &'a Path,
    md: ModelDescription,
    /// Units of SimpleTypes by name, to resolve `declaredType`.
    type_units: HashMap<String, String>,
    /// `min` and `max` of SimpleTypes by name.
    type_ranges: HashMap<String, (Option<f64>, Option<f64>)>,
    current_type: Option<String>,
    current_var: Option<ScalarVariable>,
    var_has_type: bool,
    variability_explicit: bool,
    seen_root: bool,
    /// Unique elements met so far ("fmiModelDescription/CoSimulation") and their lines.
    unique_seen: HashMap<String, usize>,
    /// The file is FMI 3.0.
    v3: bool,
    /// FMI 3.0: the type element of the variable being read and why it is not moved, if it is not.
    unmoved3: Option<(String, String)>,
    /// FMI 3.0: value references of the variables not moved.
    skipped_vrs: Vec<u32>,
    /// FMI 3.0: the `<Dimension>`s of the variable being read (none: a scalar).
    dims3: Vec<fmi3::Dim>,
    /// FMI 3.0: the arrays read, expanded into their elements at the end of the file (a
    /// dimension may name a parameter declared after the array).
    arrays3: Vec<fmi3::PendingArray>,
    /// FMI 3.0: `<ModelStructure><Output>` value references.
    output_vrs: Vec<u32>,
    /// FMI 3.0: the start value's text of the variable being read, and where it is.
    start3: Option<(String, u64)>,
}

/// `<fmiModelDescription>`'s attributes in both versions; each adds its own (`ROOT_ATTRS2`,
/// `fmi3::ROOT_ATTRS3`).
const ROOT_ATTRS: &[&str] = &[
    "fmiVersion",
    "modelName",
    "description",
    "author",
    "version",
    "copyright",
    "license",
    "generationTool",
    "generationDateAndTime",
    "variableNamingConvention",
];
const ROOT_ATTRS2: &[&str] = &["guid", "numberOfEventIndicators"];
const CS_ATTRS: &[&str] = &[
    "modelIdentifier",
    "needsExecutionTool",
    "canHandleVariableCommunicationStepSize",
    "canInterpolateInputs",
    "maxOutputDerivativeOrder",
    "canRunAsynchronuously",
    "canBeInstantiatedOnlyOncePerProcess",
    "canNotUseMemoryManagementFunctions",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "providesDirectionalDerivative",
];
const SV_ATTRS: &[&str] = &[
    "name",
    "valueReference",
    "description",
    "causality",
    "variability",
    "initial",
    "canHandleMultipleSetPerTimeInstant",
];
/// A float quantity's attributes, on FMI 2.0's `<Real>` and FMI 3.0's float types and variables.
pub(super) const QUANTITY_ATTRS: &[&str] =
    &["quantity", "unit", "displayUnit", "relativeQuantity", "min", "max", "nominal", "unbounded"];
const REAL_ATTRS: &[&[&str]] = &[&["declaredType", "start", "derivative", "reinit"], QUANTITY_ATTRS];
const INT_ATTRS: &[&[&str]] = &[&["declaredType", "quantity", "min", "max", "start"]];
const BOOL_ATTRS: &[&[&str]] = &[&["declaredType", "start"]];
const DEFAULT_EXPERIMENT_ATTRS: &[&str] = &["startTime", "stopTime", "tolerance", "stepSize"];

impl<'a> Parser<'a> {
    fn new(xml: &'a str, path: &'a Path) -> Self {
        Parser {
            xml,
            path,
            md: ModelDescription::default(),
            type_units: HashMap::new(),
            type_ranges: HashMap::new(),
            current_type: None,
            current_var: None,
            var_has_type: false,
            variability_explicit: false,
            seen_root: false,
            unique_seen: HashMap::new(),
            v3: false,
            unmoved3: None,
            skipped_vrs: Vec::new(),
            dims3: Vec::new(),
            arrays3: Vec::new(),
            output_vrs: Vec::new(),
            start3: None,
        }
    }

    fn line_at(&self, pos: u64) -> usize {
        let mut pos = (pos as usize).min(self.xml.len());
        // Positions are where the previous event ended: skip to where this one starts.
        let bytes = self.xml.as_bytes();
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        self.xml.as_bytes()[..pos].iter().filter(|&&b| b == b'\n').count() + 1
    }

    fn err(&self, pos: u64, message: impl Into<String>) -> Error {
        Error::ModelDescription {
            path: self.path.to_path_buf(),
            line: Some(self.line_at(pos)),
            message: message.into(),
        }
    }

    /// Attributes as (name, value), warning about the ones not in `known`.
    fn attrs(&mut self, e: &BytesStart, known: &[&str], pos: u64) -> Result<Vec<(String, String)>> {
        self.attrs_of(e, &[known], pos)
    }

    /// [`Parser::attrs`] with the known names in several lists.
    fn attrs_of(&mut self, e: &BytesStart, known: &[&[&str]], pos: u64) -> Result<Vec<(String, String)>> {
        let element = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let mut out = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|er| self.err(pos, format!("<{element}>: bad attribute: {er}")))?;
            let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
            let value = a
                .unescape_value()
                .map_err(|er| self.err(pos, format!("<{element} {key}>: {er}")))?
                .into_owned();
            // Namespaced attributes (xmlns, xsi:...) belong to XML, not to FMI.
            if !key.contains(':') && key != "xmlns" && !known.iter().any(|k| k.contains(&key.as_str())) {
                self.md.warnings.push(format!(
                    "line {}: unknown attribute `{key}` on <{element}> ignored",
                    self.line_at(pos)
                ));
            }
            out.push((key, value));
        }
        Ok(out)
    }

    /// The next variable before its attributes are read (in both versions): a continuous local
    /// Real, FMI 2.0's type until its type element says otherwise.
    fn next_variable(&self) -> ScalarVariable {
        ScalarVariable {
            name: String::new(),
            value_reference: 0,
            description: None,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial_attr: None,
            ty: VarType::Real,
            start: None,
            unit: None,
            declared_type: None,
            min: None,
            max: None,
            index: self.md.variables.len() + 1,
            native: Native::Float64,
            element: None,
            structural: false,
        }
    }

    /// The unit and range a variable does not give itself, from its declared type (both versions).
    fn inherit_declared_type(&self, var: &mut ScalarVariable) {
        if let Some(t) = &var.declared_type {
            if var.unit.is_none() {
                var.unit = self.type_units.get(t).cloned();
            }
            if let Some(&(lo, hi)) = self.type_ranges.get(t) {
                var.min = var.min.or(lo);
                var.max = var.max.or(hi);
            }
        }
    }

    fn bool_attr(&self, key: &str, value: &str, pos: u64) -> Result<bool> {
        match value.trim() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            other => Err(self.err(pos, format!("`{key}` must be true or false, not `{other}`"))),
        }
    }

    fn f64_attr(&self, key: &str, value: &str, pos: u64) -> Result<f64> {
        value
            .trim()
            .parse::<f64>()
            .map_err(|_| self.err(pos, format!("`{key}` must be a number, not `{value}`")))
    }

    fn run(mut self) -> Result<ModelDescription> {
        let mut reader = Reader::from_str(self.xml);
        reader.config_mut().trim_text(true);
        let mut stack: Vec<String> = Vec::new();
        loop {
            let pos = reader.buffer_position();
            let ev = reader
                .read_event()
                .map_err(|e| self.err(reader.error_position(), format!("not well-formed XML: {e}")))?;
            match ev {
                Event::Start(e) => {
                    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    self.open(&path_of(&stack), &name, &e, pos)?;
                    stack.push(name);
                }
                Event::Empty(e) => {
                    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    let path = path_of(&stack);
                    self.open(&path, &name, &e, pos)?;
                    self.close(&path, &name, pos)?;
                }
                Event::End(e) => {
                    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                    stack.pop();
                    self.close(&path_of(&stack), &name, pos)?;
                }
                Event::Eof => break,
                _ => {}
            }
        }
        if !self.seen_root {
            return Err(self.err(0, "no <fmiModelDescription> element"));
        }
        if self.v3 {
            self.finish3()?;
        }
        let md = &mut self.md;
        md.by_name = HashMap::with_capacity(md.variables.len());
        let mut first_of: HashMap<(BaseType, u32, usize), usize> = HashMap::with_capacity(md.variables.len());
        for (i, v) in md.variables.iter().enumerate() {
            if md.by_name.insert(v.name.clone(), i).is_some() {
                return Err(Error::ModelDescription {
                    path: self.path.to_path_buf(),
                    line: None,
                    message: format!("variable name `{}` is declared twice", v.name),
                });
            }
            md.alias_base.push(*first_of.entry((v.ty.base(), v.value_reference, v.offset())).or_insert(i));
        }
        Ok(self.md)
    }

    /// An element `name` opening at `path` (its ancestors from the root).
    fn open(&mut self, path: &[&str], name: &str, e: &BytesStart, pos: u64) -> Result<()> {
        self.check_placement(path, name, pos)?;
        match (path, name) {
            ([], ROOT) if self.seen_root => {
                return Err(self.err(pos, format!("a second root element <{ROOT}>: only one is allowed")))
            }
            ([], ROOT) => self.root(e, pos)?,
            ([], other) if self.seen_root => {
                return Err(self.err(
                    pos,
                    format!("a second root element <{other}> after </{ROOT}>: only one is allowed"),
                ))
            }
            ([], other) => return Err(self.err(pos, format!("root element is <{other}>, expected <{ROOT}>"))),
            ([ROOT], "CoSimulation") => self.co_simulation(e, pos)?,
            ([ROOT, "ModelVariables"], ty) if self.v3 && fmi3::TYPES3.contains(&ty) => {
                self.variable3(ty, e, pos)?
            }
            ([ROOT, "ModelVariables", _], child) if self.v3 => self.variable_child3(child, e, pos)?,
            ([ROOT, "ModelStructure"], "Output") if self.v3 => self.structure_output3(e, pos)?,
            ([ROOT, "TypeDefinitions"], t) if self.v3 && t.ends_with("Type") => self.simple_type3(e, pos)?,
            ([ROOT], "ModelExchange") => self.md.has_model_exchange = true,
            ([ROOT], "DefaultExperiment") => self.default_experiment(e, pos)?,
            ([ROOT, "UnitDefinitions"], "Unit") => {
                for (k, v) in self.attrs(e, &["name"], pos)? {
                    if k == "name" {
                        self.md.unit_names.push(v);
                    }
                }
            }
            ([ROOT, "LogCategories"], "Category") => {
                for (k, v) in self.attrs(e, &["name", "description"], pos)? {
                    if k == "name" {
                        self.md.log_categories.push(v);
                    }
                }
            }
            ([ROOT, "TypeDefinitions"], "SimpleType") => {
                self.current_type = None;
                for (k, v) in self.attrs(e, &["name", "description"], pos)? {
                    if k == "name" {
                        self.current_type = Some(v);
                    }
                }
            }
            ([ROOT, "TypeDefinitions", "SimpleType"], ty @ ("Real" | "Integer" | "Enumeration")) => {
                self.simple_type(ty, e, pos)?
            }
            ([ROOT, "ModelVariables"], "ScalarVariable") => self.scalar_variable(e, pos)?,
            (
                [ROOT, "ModelVariables", "ScalarVariable"],
                ty @ ("Real" | "Integer" | "Boolean" | "String" | "Enumeration"),
            ) => self.variable_type(ty, e, pos)?,
            ([ROOT, "ModelStructure", "Outputs"], "Unknown") => {
                for (k, v) in self.attrs(e, &["index", "dependencies", "dependenciesKind"], pos)? {
                    if k == "index" {
                        let i = v.trim().parse::<usize>().map_err(|_| {
                            self.err(pos, format!("ModelStructure index `{v}` is not a positive integer"))
                        })?;
                        self.md.structure_outputs.push(i);
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// Elements allowed once are met once; unknown children of the root are warned about.
    fn check_placement(&mut self, path: &[&str], name: &str, pos: u64) -> Result<()> {
        let unique_here = matches!(path, [ROOT] | [ROOT, "ModelStructure"]) && UNIQUE.contains(&name);
        if unique_here {
            let key = format!("{}/{name}", path.join("/"));
            if let Some(first) = self.unique_seen.insert(key, self.line_at(pos)) {
                return Err(self.err(
                    pos,
                    format!(
                        "a second <{name}> in <{}> (the first is on line {first}): only one is allowed",
                        path[path.len() - 1]
                    ),
                ));
            }
        }
        if path == [ROOT] && !ROOT_CHILDREN.contains(&name) {
            self.md
                .warnings
                .push(format!("line {}: unknown element <{name}> in <{ROOT}> ignored", self.line_at(pos)));
        }
        Ok(())
    }

    /// `<fmiModelDescription>`: FMI 2.0 or 3.0, its guid (instantiation token) and model name.
    fn root(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        self.seen_root = true;
        self.v3 =
            e.try_get_attribute("fmiVersion").ok().flatten().is_some_and(|a| a.value.starts_with(b"3."));
        let (own, token_attr) =
            if self.v3 { (fmi3::ROOT_ATTRS3, "instantiationToken") } else { (ROOT_ATTRS2, "guid") };
        let mut guid = None;
        let mut model_name = None;
        let mut version = None;
        for (k, v) in self.attrs_of(e, &[ROOT_ATTRS, own], pos)? {
            match k.as_str() {
                "fmiVersion" => version = Some(v),
                "modelName" => model_name = Some(v),
                t if t == token_attr => guid = Some(v),
                "description" => self.md.description = Some(v),
                "generationTool" => self.md.generation_tool = Some(v),
                "variableNamingConvention" => self.md.variable_naming_convention = Some(v),
                _ => {}
            }
        }
        let version = version.ok_or_else(|| self.err(pos, "missing attribute `fmiVersion`"))?;
        if !version.starts_with("2.") && !self.v3 {
            return Err(
                self.err(pos, format!("fmiVersion is `{version}`: only FMI 2.0 and 3.0 are supported"))
            );
        }
        self.md.fmi_version = version;
        self.md.guid = guid.ok_or_else(|| self.err(pos, format!("missing attribute `{token_attr}`")))?;
        self.md.model_name = model_name.ok_or_else(|| self.err(pos, "missing attribute `modelName`"))?;
        Ok(())
    }

    /// `<CoSimulation>`: its capabilities and a model identifier that is a plain file name.
    fn co_simulation(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        let mut cs = CoSimulation::default();
        if self.v3 {
            cs = self.co_simulation3(e, pos)?;
        }
        let attrs = if self.v3 { Vec::new() } else { self.attrs(e, CS_ATTRS, pos)? };
        for (k, v) in attrs {
            match k.as_str() {
                "modelIdentifier" => cs.model_identifier = v,
                "needsExecutionTool" => cs.needs_execution_tool = self.bool_attr(&k, &v, pos)?,
                "canHandleVariableCommunicationStepSize" => {
                    cs.can_handle_variable_communication_step_size = self.bool_attr(&k, &v, pos)?
                }
                "canInterpolateInputs" => cs.can_interpolate_inputs = self.bool_attr(&k, &v, pos)?,
                "maxOutputDerivativeOrder" => {
                    cs.max_output_derivative_order = v.trim().parse().map_err(|_| {
                        self.err(pos, "`maxOutputDerivativeOrder` must be an unsigned integer")
                    })?
                }
                "canRunAsynchronuously" => cs.can_run_asynchronuously = self.bool_attr(&k, &v, pos)?,
                "canBeInstantiatedOnlyOncePerProcess" => {
                    cs.can_be_instantiated_only_once_per_process = self.bool_attr(&k, &v, pos)?
                }
                "canNotUseMemoryManagementFunctions" => {
                    cs.can_not_use_memory_management_functions = self.bool_attr(&k, &v, pos)?
                }
                "canGetAndSetFMUstate" => cs.can_get_and_set_fmu_state = self.bool_attr(&k, &v, pos)?,
                "canSerializeFMUstate" => cs.can_serialize_fmu_state = self.bool_attr(&k, &v, pos)?,
                "providesDirectionalDerivative" => {
                    cs.provides_directional_derivative = self.bool_attr(&k, &v, pos)?
                }
                _ => {}
            }
        }
        if cs.model_identifier.is_empty() {
            return Err(self.err(pos, "<CoSimulation> has no `modelIdentifier`"));
        }
        // It names the binary binaries/<platform>/<modelIdentifier>.so: anything but a
        // plain file name could make the master load a library outside the FMU.
        let id = &cs.model_identifier;
        if id.contains(['/', '\\', '\0']) || id.contains("..") {
            return Err(self.err(
                        pos,
                        format!(
                            "modelIdentifier `{}` is not a plain file name (no `/`, `\\`, `..`): it names the binary in binaries/",
                            id.escape_debug()
                        ),
                    ));
        }
        self.md.co_simulation = Some(cs);
        Ok(())
    }

    fn default_experiment(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        let mut d = DefaultExperiment::default();
        for (k, v) in self.attrs(e, DEFAULT_EXPERIMENT_ATTRS, pos)? {
            let x = match k.as_str() {
                "startTime" => &mut d.start_time,
                "stopTime" => &mut d.stop_time,
                "tolerance" => &mut d.tolerance,
                "stepSize" => &mut d.step_size,
                _ => continue,
            };
            *x = Some(self.f64_attr(&k, &v, pos)?);
        }
        self.md.default_experiment = Some(d);
        Ok(())
    }

    /// The type element of a `<SimpleType>`: its unit and range, by type name.
    fn simple_type(&mut self, ty: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let tname = self.current_type.clone();
        let known = if ty == "Real" { REAL_ATTRS } else { INT_ATTRS };
        let mut range = (None, None);
        for (k, v) in self.attrs_of(e, known, pos)? {
            match k.as_str() {
                "unit" => {
                    if let Some(t) = &tname {
                        self.type_units.insert(t.clone(), v);
                    }
                }
                "min" => range.0 = Some(self.f64_attr("min", &v, pos)?),
                "max" => range.1 = Some(self.f64_attr("max", &v, pos)?),
                _ => {}
            }
        }
        if let Some(t) = tname {
            self.type_ranges.insert(t, range);
        }
        Ok(())
    }

    /// `<ScalarVariable>`'s attributes; its type element follows ([`Parser::variable_type`]).
    fn scalar_variable(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        let mut name = None;
        let mut vr = None;
        let mut description = None;
        let mut causality = Causality::Local;
        let mut variability = None;
        let mut initial = None;
        for (k, v) in self.attrs(e, SV_ATTRS, pos)? {
            match k.as_str() {
                "name" => name = Some(v),
                "valueReference" => {
                    vr = Some(v.trim().parse::<u32>().map_err(|_| {
                        self.err(pos, format!("valueReference `{v}` is not an unsigned 32-bit integer"))
                    })?)
                }
                "description" => description = Some(v),
                "causality" => {
                    causality = Causality::parse(&v)
                        .ok_or_else(|| self.err(pos, format!("unknown causality `{v}`")))?
                }
                "variability" => {
                    variability = Some(
                        Variability::parse(&v)
                            .ok_or_else(|| self.err(pos, format!("unknown variability `{v}`")))?,
                    )
                }
                "initial" => {
                    initial = Some(
                        Initial::parse(&v).ok_or_else(|| self.err(pos, format!("unknown initial `{v}`")))?,
                    )
                }
                _ => {}
            }
        }
        let name = name.ok_or_else(|| self.err(pos, "<ScalarVariable> without `name`"))?;
        let vr = vr.ok_or_else(|| self.err(pos, format!("variable `{name}` has no `valueReference`")))?;
        self.variability_explicit = variability.is_some();
        self.current_var = Some(ScalarVariable {
            name,
            value_reference: vr,
            description,
            causality,
            variability: variability.unwrap_or(Variability::Continuous),
            initial_attr: initial,
            ..self.next_variable()
        });
        self.var_has_type = false;
        Ok(())
    }

    /// The type element of a `<ScalarVariable>`: its type, start, unit and range (the declared
    /// type's where the variable gives none).
    fn variable_type(&mut self, ty: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let (vt, known) = match ty {
            "Real" => (VarType::Real, REAL_ATTRS),
            "Integer" => (VarType::Integer, INT_ATTRS),
            "Enumeration" => (VarType::Enumeration, INT_ATTRS),
            "Boolean" => (VarType::Boolean, BOOL_ATTRS),
            _ => (VarType::String, BOOL_ATTRS),
        };
        let attrs = self.attrs_of(e, known, pos)?;
        let Some(mut var) = self.current_var.take() else {
            return Ok(());
        };
        if self.var_has_type {
            return Err(self.err(
                pos,
                format!("variable `{}` has a second type element <{ty}>: only one is allowed", var.name),
            ));
        }
        var.ty = vt;
        var.native = match vt {
            VarType::Real => Native::Float64,
            VarType::Integer | VarType::Enumeration => Native::Int32,
            VarType::Boolean => Native::Boolean,
            VarType::String => Native::String,
        };
        for (k, v) in attrs {
            match k.as_str() {
                "start" => {
                    var.start = Some(match vt {
                        VarType::Real => Value::Real(self.f64_attr("start", &v, pos)?),
                        VarType::Integer | VarType::Enumeration => {
                            Value::Integer(v.trim().parse().map_err(|_| {
                                self.err(
                                    pos,
                                    format!("variable `{}`: start `{v}` is not a 32-bit integer", var.name),
                                )
                            })?)
                        }
                        VarType::Boolean => Value::Boolean(self.bool_attr("start", &v, pos)?),
                        VarType::String => Value::String(v),
                    })
                }
                "unit" => var.unit = Some(v),
                "declaredType" => var.declared_type = Some(v),
                "min" if vt != VarType::Boolean && vt != VarType::String => {
                    var.min = Some(self.f64_attr("min", &v, pos)?)
                }
                "max" if vt != VarType::Boolean && vt != VarType::String => {
                    var.max = Some(self.f64_attr("max", &v, pos)?)
                }
                _ => {}
            }
        }
        self.inherit_declared_type(&mut var);
        // Variability defaults to continuous, which only Real may be; an exporter that
        // omits it on an Integer means discrete.
        if vt != VarType::Real && var.variability == Variability::Continuous && !self.variability_explicit {
            var.variability = Variability::Discrete;
            self.md.warnings.push(format!(
                "line {}: {vt} variable `{}` states no variability; taken as discrete",
                self.line_at(pos),
                var.name
            ));
        }
        self.var_has_type = true;
        self.current_var = Some(var);
        Ok(())
    }

    /// An element `name` closing at `path` (its ancestors).
    fn close(&mut self, path: &[&str], name: &str, pos: u64) -> Result<()> {
        if self.v3 && path == [ROOT, "ModelVariables"] {
            self.close_variable3()?;
        } else if path == [ROOT, "ModelVariables"] && name == "ScalarVariable" {
            if let Some(v) = self.current_var.take() {
                if !self.var_has_type {
                    return Err(self.err(
                        pos,
                        format!("variable `{}` has no type element (Real, Integer, ...)", v.name),
                    ));
                }
                self.md.variables.push(v);
            }
        } else if path == [ROOT, "TypeDefinitions"] && name == "SimpleType" {
            self.current_type = None;
        }
        Ok(())
    }
}

fn path_of(stack: &[String]) -> Vec<&str> {
    stack.iter().map(String::as_str).collect()
}

/// A number for people: at most 12 significant digits, so that `0.8999999999999999` (a sum of
/// steps) reads `0.9`; integers without a fraction, very large and small ones in `e` notation.
pub fn readable(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let exp = x.abs().log10().floor();
    if !(-5.0..15.0).contains(&exp) {
        let s = format!("{x:.11e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}");
    }
    let decimals = (11.0 - exp).max(0.0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod readable_tests {
    use super::readable;

    #[test]
    fn numbers_read_as_people_write_them() {
        assert_eq!(readable(0.8999999999999999), "0.9");
        assert_eq!(readable(3.0), "3");
        assert_eq!(readable(0.001), "0.001");
        assert_eq!(readable(1e300), "1e300");
        assert_eq!(readable(-2.5e-9), "-2.5e-9");
        assert_eq!(readable(0.03378703), "0.03378703");
        assert_eq!(readable(8.1501e9), "8150100000");
        assert_eq!(readable(1e-11), "1e-11");
        assert_eq!(readable(f64::NAN), "NaN");
        assert_eq!(readable(0.0), "0");
    }
}
