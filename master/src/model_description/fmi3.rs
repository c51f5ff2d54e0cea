//! The FMI 3.0 elements of `modelDescription.xml`, read into the same [`ModelDescription`] as
//! FMI 2.0's: a variable is its type element (`<Float64 name=... start=.../>`), a String's start
//! is a `<Start value=.../>` child, `<ModelStructure>` lists value references, and the
//! capability flags are spelled `canGetAndSetFMUState`.
//!
//! Every numeric type, Boolean, String and Enumeration is read, each with its C type
//! ([`Native`]). An array (`<Dimension>`) becomes one variable per element, `y[1]`, `y[2]`, or
//! `A[1,2]` (row-major, as FMI 3.0 stores it), sized by its fixed dimensions or by the start
//! values of the parameters they name. Binary, Clock and arrays of Strings are listed in
//! [`ModelDescription::unmoved`] with the reason: they are not moved (and a Clock makes the
//! FMU refused at load).

use super::*;

/// FMI 3.0's own attribute of `<fmiModelDescription>`, beside those of both versions.
pub(super) const ROOT_ATTRS3: &[&str] = &["instantiationToken"];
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
const VAR_ATTRS3: &[&[&str]] = &[
    QUANTITY_ATTRS,
    &[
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
    ],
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

/// A `<Dimension>`: a fixed size, or the value reference of the (structural) parameter that
/// holds it.
#[derive(Debug, Clone, Copy)]
pub(super) enum Dim {
    Fixed(usize),
    Parameter(u32),
}

/// An array read but not yet expanded (see `Parser::arrays3`): the template variable at `at` in
/// the variables, its dimensions and its start values' text (and where it is).
pub(super) struct PendingArray {
    at: usize,
    dims: Vec<Dim>,
    start: Option<(String, u64)>,
}

/// The master's value kind and C type of an FMI 3.0 type element, or why it does not move it.
fn moved(ty: &str) -> std::result::Result<(VarType, Native), String> {
    if ty == "Enumeration" {
        return Ok((VarType::Enumeration, Native::Int64));
    }
    match Native::from_fmi3(ty) {
        Some(n) => Ok((n.kind(), n)),
        None if ty == "Clock" => {
            Err("a Clock: clocks need Event Mode or Scheduled Execution, which this master does not offer"
                .into())
        }
        None => Err(format!("a {ty}: this master does not move {ty} values")),
    }
}

/// `A[2,3]`: the name of the element at 0-based row-major `offset` of an array of `shape`.
fn element_name(array: &str, shape: &[usize], mut offset: usize) -> String {
    let mut index = vec![0; shape.len()];
    for (i, &n) in shape.iter().enumerate().rev() {
        index[i] = offset % n + 1;
        offset /= n;
    }
    let index: Vec<String> = index.iter().map(usize::to_string).collect();
    format!("{array}[{}]", index.join(","))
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
    /// move is noted in `unmoved3`, and joins [`ModelDescription::unmoved`] at its end.
    pub(super) fn variable3(&mut self, ty: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let attrs = self.attrs_of(e, VAR_ATTRS3, pos)?;
        let mut var = ScalarVariable {
            ty: moved(ty).map_or(VarType::Real, |m| m.0),
            native: moved(ty).map_or(Native::Float64, |m| m.1),
            ..self.next_variable()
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
                "causality" if v == "structuralParameter" => {
                    var.causality = Causality::Parameter;
                    var.structural = true;
                }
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
                "min" if var.native.kind() != VarType::String && moved(ty).is_ok() => {
                    var.min = Some(self.f64_attr("min", v, pos)?)
                }
                "max" if var.native.kind() != VarType::String && moved(ty).is_ok() => {
                    var.max = Some(self.f64_attr("max", v, pos)?)
                }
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
        self.inherit_declared_type(&mut var);
        self.unmoved3 = moved(ty).err().map(|why| (ty.to_string(), why));
        self.dims3.clear();
        // Parsed at the element's end: a `<Dimension>` child may yet make it an array, whose
        // start holds several values.
        self.start3 = start.map(|s| (s, pos));
        self.current_var = Some(var);
        self.var_has_type = true;
        Ok(())
    }

    /// A start value's text as the variable's type (an integer within its C type and 32 bits).
    fn start_value(&self, var: &ScalarVariable, text: &str, pos: u64) -> Result<Value> {
        Ok(match var.ty {
            VarType::Real => Value::Real(self.f64_attr("start", text, pos)?),
            VarType::Integer | VarType::Enumeration => {
                let x: i128 = text.trim().parse().map_err(|_| {
                    self.err(pos, format!("variable `{}`: start `{text}` is not an integer", var.name))
                })?;
                var.native
                    .check_int(x)
                    .map_err(|m| self.err(pos, format!("variable `{}`: start {m}", var.name)))?;
                Value::Integer(x as i32)
            }
            VarType::Boolean => Value::Boolean(self.bool_attr("start", text, pos)?),
            VarType::String => Value::String(text.to_string()),
        })
    }

    /// A child of a variable's element: `<Start value=.../>` (Strings, Binaries) or
    /// `<Dimension>` (an array).
    pub(super) fn variable_child3(&mut self, child: &str, e: &BytesStart, pos: u64) -> Result<()> {
        let Some(var) = self.current_var.take() else {
            return Ok(());
        };
        match child {
            "Dimension" => {
                let mut dim = None;
                for (k, v) in self.attrs(e, &["start", "valueReference"], pos)? {
                    let n = v.trim().parse::<u64>().map_err(|_| {
                        self.err(
                            pos,
                            format!(
                                "array `{}`: <Dimension {k}=\"{v}\"> is not an unsigned integer",
                                var.name
                            ),
                        )
                    })?;
                    dim = Some(match k.as_str() {
                        "start" => Dim::Fixed(usize::try_from(n).unwrap_or(usize::MAX)),
                        _ => Dim::Parameter(u32::try_from(n).map_err(|_| {
                            self.err(
                                pos,
                                format!("array `{}`: value reference {n} does not fit 32 bits", var.name),
                            )
                        })?),
                    });
                }
                let dim = dim.ok_or_else(|| {
                    self.err(
                        pos,
                        format!("array `{}`: <Dimension> needs `start` or `valueReference`", var.name),
                    )
                })?;
                self.dims3.push(dim);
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

    /// The end of a variable's element: it joins the variables (with its start value; an
    /// array waits for the end of the file), or the unmoved ones.
    pub(super) fn close_variable3(&mut self) -> Result<()> {
        let start = self.start3.take();
        let dims = std::mem::take(&mut self.dims3);
        let Some(mut v) = self.current_var.take() else {
            return Ok(());
        };
        let unmoved = self.unmoved3.take().or_else(|| {
            (!dims.is_empty() && v.ty == VarType::String).then(|| {
                ("String".to_string(), "an array of Strings, which this master does not move".to_string())
            })
        });
        if let Some((ty, reason)) = unmoved {
            self.skipped_vrs.push(v.value_reference);
            self.md.unmoved.push(Unmoved {
                name: v.name,
                value_reference: v.value_reference,
                ty,
                causality: v.causality,
                variability: v.variability,
                description: v.description,
                start: start.map(|s| s.0),
                reason,
            });
            return Ok(());
        }
        if dims.is_empty() {
            if let Some((s, pos)) = start {
                v.start = Some(self.start_value(&v, &s, pos)?);
            }
        } else {
            self.arrays3.push(PendingArray { at: self.md.variables.len(), dims, start });
        }
        self.md.variables.push(v);
        Ok(())
    }

    /// An array's size along `dim`: fixed, or the start value of the integer parameter it
    /// names (this master enters no Configuration Mode, so a structural parameter keeps it).
    fn dimension(&self, array: &str, dim: Dim) -> Result<usize> {
        let vr = match dim {
            Dim::Fixed(n) => return Ok(n),
            Dim::Parameter(vr) => vr,
        };
        let holder = self.md.variables.iter().find(|v| v.value_reference == vr && v.element.is_none());
        match holder.map(|v| (v, &v.start)) {
            Some((_, Some(Value::Integer(n)))) if *n >= 0 => Ok(*n as usize),
            Some((v, _)) => Err(self.unlocated(format!("array `{array}`: its dimension `{}` (value reference {vr}) has no start value that is a size", v.name
            ))),
            None => Err(self.unlocated(format!(
                "array `{array}`: its dimension names value reference {vr}, which is no integer variable"
            ))),
        }
    }

    /// An error about the file as a whole (an array is expanded after the last line).
    fn unlocated(&self, message: String) -> Error {
        Error::ModelDescription { path: self.path.to_path_buf(), line: None, message }
    }

    /// `pending`'s elements, each a variable of its own (`y[1]`, `y[2]`, ...) with its start.
    fn elements(&self, pending: &PendingArray) -> Result<Vec<ScalarVariable>> {
        let template = &self.md.variables[pending.at];
        let shape = pending
            .dims
            .iter()
            .map(|&d| self.dimension(&template.name, d))
            .collect::<Result<Vec<usize>>>()?;
        let len = shape.iter().product::<usize>();
        let starts = match &pending.start {
            None => vec![None; len],
            Some((text, pos)) => {
                let words: Vec<&str> = text.split_whitespace().collect();
                if words.len() != len {
                    return Err(self.err(
                        *pos,
                        format!(
                            "array `{}` has {len} values (dimensions {shape:?}) but its start gives {}",
                            template.name,
                            words.len()
                        ),
                    ));
                }
                let start = |w: &&str| self.start_value(template, w, *pos).map(Some);
                words.iter().map(start).collect::<Result<Vec<_>>>()?
            }
        };
        Ok((starts.into_iter().enumerate())
            .map(|(offset, start)| ScalarVariable {
                name: element_name(&template.name, &shape, offset),
                start,
                element: Some(Element { array: template.name.clone(), offset, len }),
                ..template.clone()
            })
            .collect())
    }

    /// A `<Float64Type>` (and the other type definitions): its unit and range, by name.
    pub(super) fn simple_type3(&mut self, e: &BytesStart, pos: u64) -> Result<()> {
        let mut name = None;
        let mut unit = None;
        let mut range = (None, None);
        let known: &[&[&str]] = &[&["name", "description", "mimeType", "maxSize"], QUANTITY_ATTRS];
        for (k, v) in self.attrs_of(e, known, pos)? {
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

    /// After the file: the arrays expanded into their elements, and ModelStructure's value
    /// references as the 1-based indices FMI 2.0 uses (every element of an array output; the
    /// variables not moved are left out).
    pub(super) fn finish3(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.arrays3);
        let expanded = pending.iter().map(|p| self.elements(p)).collect::<Result<Vec<_>>>()?;
        for (p, elements) in pending.iter().zip(expanded).rev() {
            self.md.variables.splice(p.at..=p.at, elements);
        }
        for (i, v) in self.md.variables.iter_mut().enumerate() {
            v.index = i + 1;
        }
        let mut index_of: HashMap<u32, Vec<usize>> = HashMap::new();
        for v in &self.md.variables {
            index_of.entry(v.value_reference).or_default().push(v.index);
        }
        self.md.structure_outputs = (self.output_vrs.iter())
            .filter(|vr| !self.skipped_vrs.contains(vr))
            .filter_map(|vr| index_of.get(vr))
            .flatten()
            .copied()
            .collect();
        Ok(())
    }
}
