//! The FMI 3.0 elements of `modelDescription.xml`, read into the same [`ModelDescription`] as
//! FMI 2.0's: a variable is its type element (`<Float64 name=... start=.../>`), a String's start
//! is a `<Start value=.../>` child, `<ModelStructure>` lists value references, and the
//! capability flags are spelled `canGetAndSetFMUState`.
//!
//! This master moves four types, FMI 2.0's four: Float64 (Real), Int32 (Integer), Boolean and
//! String. A variable of another type (Float32, the other integers, an Int64 Enumeration,
//! Binary, Clock) or an array (`<Dimension>`) is listed in [`ModelDescription::skipped`] with the
//! reason, not loaded: it can be neither connected nor recorded, and the FMU still runs.

use super::*;

pub(super) const ROOT_ATTRS3: &[&str] = &[
    "fmiVersion",
    "modelName",
    "instantiationToken",
    "description",
    "author",
    "version",
    "copyright",
    "license",
    "generationTool",
    "generationDateAndTime",
    "variableNamingConvention",
];
const CS_ATTRS3: &[&str] = &[
    "modelIdentifier",
    "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUState",
    "canSerializeFMUState",
    "providesDirectionalDerivatives",
    "providesAdjointDerivatives",
    "providesPerElementDependencies",
    "maxOutputDerivativeOrder",
    "providesIntermediateUpdate",
    "mightReturnEarlyFromDoStep",
    "canReturnEarlyAfterIntermediateUpdate",
    "fixedInternalStepSize",
    "recommendedIntermediateInputSmoothness",
    "canHandleVariableCommunicationStepSize",
    "hasEventMode",
    "providesEvaluateDiscreteStates",
];
const VAR_ATTRS3: &[&str] = &[
    "name",
    "valueReference",
    "description",
    "causality",
    "variability",
    "canHandleMultipleSetPerTimeInstant",
    "intermediateUpdate",
    "previous",
    "clocks",
    "declaredType",
    "initial",
    "quantity",
    "unit",
    "displayUnit",
    "relativeQuantity",
    "unbounded",
    "min",
    "max",
    "nominal",
    "start",
    "derivative",
    "reinit",
    "mimeType",
    "maxSize",
    "canBeDeactivated",
    "priority",
    "intervalVariability",
    "intervalDecimal",
    "shiftDecimal",
    "supportsFraction",
    "resolution",
    "intervalCounter",
    "shiftCounter",
];
/// The type elements of `<ModelVariables>`.
pub(super) const TYPES3: &[&str] = &[
    "Float32",
    "Float64",
    "Int8",
    "UInt8",
    "Int16",
    "UInt16",
    "Int32",
    "UInt32",
    "Int64",
    "UInt64",
    "Boolean",
    "String",
    "Binary",
    "Enumeration",
    "Clock",
];

/// The master's type for an FMI 3.0 type element, if it moves that type.
fn moved(ty: &str) -> Option<VarType> {
    match ty {
        "Float64" => Some(VarType::Real),
        "Int32" => Some(VarType::Integer),
        "Boolean" => Some(VarType::Boolean),
        "String" => Some(VarType::String),
        _ => None,
    }
}

impl Parser<'_> {
    /// `<CoSimulation>` of FMI 3.0.
    pub(super) fn co_simulation3(&mut self, e: &BytesStart, pos: u64) -> Result<CoSimulation> {
        let mut cs = CoSimulation::default();
        for (k, v) in self.attrs(e, CS_ATTRS3, pos)? {
            let flag = |p: &Self| p.bool_attr(&k, &v, pos);
            match k.as_str() {
                "modelIdentifier" => cs.model_identifier = v.clone(),
                "needsExecutionTool" => cs.needs_execution_tool = flag(self)?,
                "canHandleVariableCommunicationStepSize" => {
                    cs.can_handle_variable_communication_step_size = flag(self)?
                }
                "canBeInstantiatedOnlyOncePerProcess" => {
                    cs.can_be_instantiated_only_once_per_process = flag(self)?
                }
                "canGetAndSetFMUState" => cs.can_get_and_set_fmu_state = flag(self)?,
                "canSerializeFMUState" => cs.can_serialize_fmu_state = flag(self)?,
                "providesDirectionalDerivatives" => cs.provides_directional_derivative = flag(self)?,
                "hasEventMode" => cs.has_event_mode = flag(self)?,
                "providesIntermediateUpdate" => cs.provides_intermediate_update = flag(self)?,
                "mightReturnEarlyFromDoStep" => cs.might_return_early = flag(self)?,
                "maxOutputDerivativeOrder" => {
                    cs.max_output_derivative_order = v.trim().parse().map_err(|_| {
                        self.err(pos, "`maxOutputDerivativeOrder` must be an unsigned integer")
                    })?
                }
                _ => {}
            }
        }
        Ok(cs)
    }

    /// A type element of `<ModelVariables>`: the variable itself. One this master does not
    /// move is noted in `skipped` and parsed no further.
    pub(super) fn variable3(&mut self, ty: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let attrs = self.attrs(e, VAR_ATTRS3, pos)?;
        let mut var = ScalarVariable {
            name: String::new(),
            value_reference: 0,
            description: None,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial_attr: None,
            ty: moved(ty).unwrap_or(VarType::Real),
            start: None,
            unit: None,
            declared_type: None,
            min: None,
            max: None,
            index: self.md.variables.len() + 1,
        };
        let mut variability = None;
        let mut start = None;
        for (k, v) in &attrs {
            match k.as_str() {
                "name" => var.name = v.clone(),
                "valueReference" => {
                    var.value_reference = v.trim().parse::<u32>().map_err(|_| {
                        self.err(pos, format!("valueReference `{v}` is not an unsigned 32-bit integer"))
                    })?
                }
                "description" => var.description = Some(v.clone()),
                "causality" if v == "structuralParameter" => var.causality = Causality::Parameter,
                "causality" => {
                    var.causality = Causality::parse(v)
                        .ok_or_else(|| self.err(pos, format!("unknown causality `{v}`")))?
                }
                "variability" => {
                    variability = Some(
                        Variability::parse(v)
                            .ok_or_else(|| self.err(pos, format!("unknown variability `{v}`")))?,
                    )
                }
                "initial" => {
                    var.initial_attr = Some(
                        Initial::parse(v).ok_or_else(|| self.err(pos, format!("unknown initial `{v}`")))?,
                    )
                }
                "start" => start = Some(v.clone()),
                "unit" => var.unit = Some(v.clone()),
                "declaredType" => var.declared_type = Some(v.clone()),
                "min" if moved(ty).is_some() => var.min = Some(self.f64_attr("min", v, pos)?),
                "max" if moved(ty).is_some() => var.max = Some(self.f64_attr("max", v, pos)?),
                _ => {}
            }
        }
        if var.name.is_empty() {
            return Err(self.err(pos, format!("<{ty}> variable without `name`")));
        }
        if !attrs.iter().any(|(k, _)| k == "valueReference") {
            return Err(self.err(pos, format!("variable `{}` has no `valueReference`", var.name)));
        }
        // Variability defaults to continuous for floats, discrete for the rest (FMI 3.0 2.4.7.4).
        var.variability = variability.unwrap_or(if matches!(ty, "Float64" | "Float32") {
            Variability::Continuous
        } else {
            Variability::Discrete
        });
        if let Some(t) = &var.declared_type {
            if var.unit.is_none() {
                var.unit = self.type_units.get(t).cloned();
            }
            if let Some(&(lo, hi)) = self.type_ranges.get(t) {
                var.min = var.min.or(lo);
                var.max = var.max.or(hi);
            }
        }
        self.skip3 = match moved(ty) {
            None => Some(format!("{}: FMI 3.0 type {ty}, which this master does not move", var.name)),
            Some(_) if var.causality == Causality::Independent => None,
            Some(_) => None,
        };
        // Parsed at the element's end: a `<Dimension>` child may yet make it an array, whose
        // start holds several values.
        self.start3 = start.map(|s| (s, pos));
        self.current_var = Some(var);
        self.var_has_type = true;
        Ok(())
    }

    /// A start value's text as the variable's type.
    fn start_value(&self, var: &ScalarVariable, text: &str, pos: u64) -> Result<Value> {
        Ok(match var.ty {
            VarType::Real => Value::Real(self.f64_attr("start", text, pos)?),
            VarType::Integer | VarType::Enumeration => Value::Integer(text.trim().parse().map_err(|_| {
                self.err(pos, format!("variable `{}`: start `{text}` is not a 32-bit integer", var.name))
            })?),
            VarType::Boolean => Value::Boolean(self.bool_attr("start", text, pos)?),
            VarType::String => Value::String(text.to_string()),
        })
    }

    /// A child of a variable's element: `<Start value=.../>` (Strings, Binaries) or
    /// `<Dimension>` (an array, which this master does not move).
    pub(super) fn variable_child3(&mut self, child: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let Some(var) = self.current_var.take() else {
            return Ok(());
        };
        match child {
            "Dimension" => {
                self.attrs(e, &["start", "valueReference"], pos)?;
                self.skip3.get_or_insert(format!(
                    "{}: an FMI 3.0 array, which this master does not move",
                    var.name
                ));
            }
            "Start" => {
                for (k, v) in self.attrs(e, &["value"], pos)? {
                    if k == "value" {
                        self.start3 = Some((v, pos));
                    }
                }
            }
            _ => {}
        }
        self.current_var = Some(var);
        Ok(())
    }

    /// The end of a variable's element: it joins the variables (with its start value), or the
    /// skipped ones.
    pub(super) fn close_variable3(&mut self) -> Result<()> {
        let start = self.start3.take();
        if let Some(mut v) = self.current_var.take() {
            match self.skip3.take() {
                Some(why) => {
                    self.skipped_vrs.push(v.value_reference);
                    self.md.skipped.push(why)
                }
                None => {
                    if let Some((s, pos)) = start {
                        v.start = Some(self.start_value(&v, &s, pos)?);
                    }
                    self.md.variables.push(v)
                }
            }
        }
        Ok(())
    }

    /// A `<Float64Type>` (and the other type definitions): its unit and range, by name.
    pub(super) fn simple_type3(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        let mut name = None;
        let mut unit = None;
        let mut range = (None, None);
        for (k, v) in self.attrs(
            e,
            &[
                "name",
                "description",
                "quantity",
                "unit",
                "displayUnit",
                "relativeQuantity",
                "min",
                "max",
                "nominal",
                "unbounded",
                "mimeType",
                "maxSize",
            ],
            pos,
        )? {
            match k.as_str() {
                "name" => name = Some(v),
                "unit" => unit = Some(v),
                "min" => range.0 = v.trim().parse().ok(),
                "max" => range.1 = v.trim().parse().ok(),
                _ => {}
            }
        }
        if let Some(n) = name {
            if let Some(u) = unit {
                self.type_units.insert(n.clone(), u);
            }
            self.type_ranges.insert(n, range);
        }
        Ok(())
    }

    /// `<ModelStructure><Output valueReference=.../>`.
    pub(super) fn structure_output3(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        for (k, v) in self.attrs(e, &["valueReference", "dependencies", "dependenciesKind"], pos)? {
            if k == "valueReference" {
                let vr = v.trim().parse::<u32>().map_err(|_| {
                    self.err(pos, format!("ModelStructure valueReference `{v}` is not an unsigned integer"))
                })?;
                self.output_vrs.push(vr);
            }
        }
        Ok(())
    }

    /// After the file: ModelStructure's value references as the 1-based indices FMI 2.0 uses
    /// (a skipped variable's are left out).
    pub(super) fn finish3(&mut self) {
        let index_of: HashMap<u32, usize> =
            self.md.variables.iter().map(|v| (v.value_reference, v.index)).collect();
        self.md.structure_outputs = (self.output_vrs.iter())
            .filter(|vr| !self.skipped_vrs.contains(vr))
            .filter_map(|vr| index_of.get(vr).copied())
            .collect();
    }
}
