//! The variable table as the glues use it: value references assigned, checked, and looked up
//! by reference and type in the per-step calls.

use crate::variable::{assign_value_references, check_table, Type, Variable};
use crate::{units, Model};

/// The table of `M` with value references assigned and checked ([`check_table`]), every unit
/// in [`units::UNITS`]. What `modelDescription.xml` of either version is written from.
pub fn checked<M: Model>() -> Result<Vec<Variable<M>>, String> {
    let mut vars = M::variables();
    assign_value_references(&mut vars);
    check_table(&vars)?;
    for v in &vars {
        if let Some(u) = v.unit {
            if units::exponents(u).is_none() {
                return Err(format!("variable {}: unit {u:?} is not in the unit table", v.name));
            }
        }
    }
    Ok(vars)
}

/// Shortest text that parses back to the same f64 (Rust's `Display` and `LowerExp` guarantee
/// the round trip): positional, unless that runs past 24 characters (`f64::MIN_POSITIVE`, the
/// lower bound that stands for `> 0`, has 310), then in exponent form.
pub fn real_text(x: f64) -> String {
    let text = format!("{x}");
    if text.len() > 24 {
        format!("{x:e}")
    } else {
        text
    }
}

/// An instance's variables, by value reference. The per-step calls check a reference against
/// `types` (one byte each) and only then touch the declaration (names, texts, boxed accessors:
/// some 200 bytes each).
pub struct Table<M> {
    vars: Vec<Variable<M>>,
    types: Vec<Type>,
}

impl<M: Model> Table<M> {
    /// The table of `M`, numbered. Not checked again: `checked` ran when the XML was written,
    /// and the binary is built from the same declaration.
    pub fn new() -> Table<M> {
        let mut vars = M::variables();
        assign_value_references(&mut vars);
        let types = vars.iter().map(Variable::ty).collect();
        Table { vars, types }
    }
}

impl<M: Model> Default for Table<M> {
    fn default() -> Self {
        Table::new()
    }
}

impl<M> Table<M> {
    /// Every variable, in value-reference order.
    pub fn vars(&self) -> &[Variable<M>] {
        &self.vars
    }

    /// Whether `vr` is a variable of type `ty`.
    #[inline]
    pub fn is(&self, vr: u32, ty: Type) -> bool {
        self.types.get(vr as usize) == Some(&ty)
    }

    /// The refusal of `vr` as a `ty`, the types spelled by `spell` as the glue's version names
    /// them (Real or Float64).
    #[cold]
    #[inline(never)]
    pub fn bad_reference(&self, vr: u32, ty: Type, spell: impl Fn(Type) -> &'static str) -> String {
        match self.vars.get(vr as usize) {
            Some(v) => format!("value reference {vr} is {} ({}), not a {}", v.name, spell(v.ty()), spell(ty)),
            None => format!("unknown {} value reference {vr}", spell(ty)),
        }
    }

    /// The refusal of a set of `vr` in `phase` (its causality and variability say why).
    #[cold]
    #[inline(never)]
    pub fn not_settable(&self, vr: u32, phase: &dyn std::fmt::Debug) -> String {
        let v = &self.vars[vr as usize];
        format!(
            "{} ({} {}) cannot be set in state {phase:?}",
            v.name,
            v.variability.as_str(),
            v.causality.as_str()
        )
    }

    /// Read the variables `vrs` into `out` through `read` (None: not of the type `read` wants;
    /// the caller has looked every reference up first).
    #[inline]
    pub fn read_into<T>(
        &self,
        model: &M,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(&crate::Access<M>, &M) -> Option<T>,
    ) {
        for (o, &vr) in out.iter_mut().zip(vrs) {
            if let Some(x) = read(&self.vars[vr as usize].access, model) {
                *o = x;
            }
        }
    }
}
