//! Values given to elements of FMI 3.0 arrays: FMI 3.0 sets an array whole (one value
//! reference, all its values), so the elements a study sets are gathered per array and the
//! others keep their start values.

use crate::error::{Error, Result};
use crate::instance::Instance;
use crate::model_description::{ModelDescription, ScalarVariable, Value};

/// Sets `parameters` (variable index, value) on `inst`: scalars one by one, each array once
/// with every value, where it is first named.
pub(crate) fn set_parameters(
    inst: &mut Instance,
    md: &ModelDescription,
    parameters: &[(usize, Value)],
) -> Result<()> {
    let mut done: Vec<&str> = Vec::new();
    for (v, value) in parameters {
        let var = &md.variables[*v];
        let Some(e) = &var.element else {
            inst.set(var, value)?;
            continue;
        };
        if done.contains(&e.array.as_str()) {
            continue;
        }
        done.push(&e.array);
        let elements = elements_of(md, &e.array);
        let values = array_values(&elements, md, parameters)?;
        inst.set_array(&elements, &values)?;
    }
    Ok(())
}

/// The elements of the array `array`, in order.
pub(crate) fn elements_of<'a>(md: &'a ModelDescription, array: &str) -> Vec<&'a ScalarVariable> {
    let mut out: Vec<&ScalarVariable> =
        md.variables.iter().filter(|v| v.element.as_ref().is_some_and(|e| e.array == array)).collect();
    out.sort_by_key(|v| v.offset());
    out
}

/// Every value of an array: the one set for an element (the last, when set twice), else its
/// start value; an element with neither is an error naming it.
fn array_values(
    elements: &[&ScalarVariable],
    md: &ModelDescription,
    parameters: &[(usize, Value)],
) -> Result<Vec<Value>> {
    elements
        .iter()
        .map(|el| {
            let set = parameters.iter().rev().find(|(v, _)| md.variables[*v].name == el.name);
            set.map(|(_, x)| x.clone()).or_else(|| el.start.clone()).ok_or_else(|| {
                Error::Usage(format!(
                    "`{}` has no start value: an FMI 3.0 array is set whole, so give every element of `{}` a value",
                    el.name,
                    el.element.as_ref().map_or("", |e| e.array.as_str())
                ))
            })
        })
        .collect()
}
