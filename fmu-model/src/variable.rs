//! The variable table: one declaration per FMU variable, carrying both its
//! `modelDescription.xml` attributes and the accessors the binary uses.

/// The type a variable is read and written as: Real (FMI 3.0's Float64), Integer (Int32),
/// Boolean, String.
pub use fmi_types::BaseType as Type;
use fmi_types::{attribute_rules as rules, Causality, Initial, Value, Variability};

type Getter<M, T> = Box<dyn Fn(&M) -> T + Send + Sync>;
type Setter<M, T> = Box<dyn Fn(&mut M, T) + Send + Sync>;
type Check<M> = Box<dyn Fn(&M, f64) -> Result<(), String> + Send + Sync>;

/// How the binary reads and writes a variable. A variable without a setter is read-only.
#[allow(missing_docs)] // the variants are the types
pub enum Access<M> {
    Real(Getter<M, f64>, Option<Setter<M, f64>>),
    Integer(Getter<M, i32>, Option<Setter<M, i32>>),
    Boolean(Getter<M, bool>, Option<Setter<M, bool>>),
    String(Getter<M, String>, Option<Setter<M, String>>),
}

/// One FMU variable. Build it with [`Variable::real`] (or `integer`, `boolean`, `string`) and
/// the role methods ([`parameter`](Variable::parameter), [`input`](Variable::input),
/// [`output`](Variable::output), ...).
pub struct Variable<M> {
    /// `name`, structured (`pin[2].force`).
    pub name: String,
    /// `description` (empty: none).
    pub description: String,
    /// `causality`.
    pub causality: Causality,
    /// `variability`.
    pub variability: Variability,
    /// `initial`, where declared.
    pub initial: Option<Initial>,
    /// The unit, one of [`crate::units::UNITS`].
    pub unit: Option<&'static str>,
    /// Inclusive lower bound (`min`), enforced on every set.
    pub min: Option<f64>,
    /// Inclusive upper bound (`max`), enforced on every set.
    pub max: Option<f64>,
    /// Filled in by [`assign_value_references`].
    pub value_reference: u32,
    /// The accessors.
    pub access: Access<M>,
    /// A rule for a Real beyond its declared range, which depends on the model (see
    /// [`Variable::check_real`]).
    pub check: Option<Check<M>>,
}

impl<M> Variable<M> {
    fn with(name: &str, access: Access<M>) -> Self {
        Variable {
            name: name.to_string(),
            description: String::new(),
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: None,
            unit: None,
            min: None,
            max: None,
            value_reference: 0,
            access,
            check: None,
        }
    }

    /// A Real variable read by `get`.
    pub fn real(name: &str, get: impl Fn(&M) -> f64 + Send + Sync + 'static) -> Self {
        Self::with(name, Access::Real(Box::new(get), None))
    }

    /// An Integer variable read by `get`.
    pub fn integer(name: &str, get: impl Fn(&M) -> i32 + Send + Sync + 'static) -> Self {
        let mut v = Self::with(name, Access::Integer(Box::new(get), None));
        v.variability = Variability::Discrete;
        v
    }

    /// A Boolean variable read by `get`.
    pub fn boolean(name: &str, get: impl Fn(&M) -> bool + Send + Sync + 'static) -> Self {
        let mut v = Self::with(name, Access::Boolean(Box::new(get), None));
        v.variability = Variability::Discrete;
        v
    }

    /// A String variable read by `get`.
    pub fn string(name: &str, get: impl Fn(&M) -> String + Send + Sync + 'static) -> Self {
        let mut v = Self::with(name, Access::String(Box::new(get), None));
        v.variability = Variability::Discrete;
        v
    }

    /// The type its accessors move.
    pub fn ty(&self) -> Type {
        match self.access {
            Access::Real(..) => Type::Real,
            Access::Integer(..) => Type::Integer,
            Access::Boolean(..) => Type::Boolean,
            Access::String(..) => Type::String,
        }
    }

    /// A fixed parameter (`causality="parameter" variability="fixed" initial="exact"`).
    pub fn parameter(mut self) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        self.initial = Some(Initial::Exact);
        self
    }

    /// A tunable parameter: may also be set between steps.
    pub fn tunable(mut self) -> Self {
        self = self.parameter();
        self.variability = Variability::Tunable;
        self
    }

    /// A parameter computed from others (`calculatedParameter`, `initial="calculated"`).
    pub fn calculated_parameter(mut self) -> Self {
        self.causality = Causality::CalculatedParameter;
        self.variability = Variability::Fixed;
        self.initial = Some(Initial::Calculated);
        self
    }

    /// An input (continuous for Real, discrete otherwise); its start is the default's value.
    pub fn input(mut self) -> Self {
        self.causality = Causality::Input;
        self.variability = self.time_variability();
        self.initial = None;
        self
    }

    /// An output computed by the model (`initial="calculated"`, no start value).
    pub fn output(mut self) -> Self {
        self.causality = Causality::Output;
        self.variability = self.time_variability();
        self.initial = Some(Initial::Calculated);
        self
    }

    /// Declare a Real output or input as piecewise constant (`variability="discrete"`).
    pub fn discrete(mut self) -> Self {
        self.variability = Variability::Discrete;
        self
    }

    fn time_variability(&self) -> Variability {
        match self.ty() {
            Type::Real => Variability::Continuous,
            _ => Variability::Discrete,
        }
    }

    /// Its unit, one of [`crate::units::UNITS`].
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    /// Its description.
    pub fn doc(mut self, text: &str) -> Self {
        self.description = text.to_string();
        self
    }

    /// Inclusive bounds, written to the XML and enforced on every set.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self
    }

    /// An inclusive lower bound.
    pub fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }

    /// An inclusive upper bound.
    pub fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }

    /// The unit (`""`: none) and inclusive bounds (`None`: unbounded) the model declares for
    /// this variable ([`param!`](crate::param)). A lower bound of `f64::MIN_POSITIVE` stands for
    /// `> 0` (the XML has no open bounds) and is named so in a refusal.
    pub fn declared(mut self, unit: &'static str, min: Option<f64>, max: Option<f64>) -> Self {
        self.unit = (!unit.is_empty()).then_some(unit);
        self.min = min;
        self.max = max;
        self
    }

    /// The declared range in words, numbers written by `num`: `[lo, hi]`, `>= lo`, `<= hi`, and
    /// `> 0` / `(0, hi]` for a lower bound of `f64::MIN_POSITIVE`; `None` when unbounded.
    pub fn range_text(&self, num: impl Fn(f64) -> String) -> Option<String> {
        let open = self.min == Some(f64::MIN_POSITIVE);
        Some(match (self.min, self.max) {
            (Some(_), Some(hi)) if open => format!("(0, {}]", num(hi)),
            (Some(_), None) if open => "> 0".to_string(),
            (Some(lo), Some(hi)) => format!("[{}, {}]", num(lo), num(hi)),
            (Some(lo), None) => format!(">= {}", num(lo)),
            (None, Some(hi)) => format!("<= {}", num(hi)),
            (None, None) => return None,
        })
    }

    /// A rule that a Real's new value must also meet, on top of the declared range, when the
    /// allowed range depends on the model's other values (a pin's protrusion on the gap
    /// R_b - R_d): `check` gets the model and the value, and returns the refusal text (naming the
    /// variable and the range) or Ok. Checked on every set.
    pub fn check_real(
        mut self,
        check: impl Fn(&M, f64) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.check = Some(Box::new(check));
        self
    }

    fn passes_check(&self, m: &M, x: f64) -> Result<(), String> {
        self.check.as_ref().map_or(Ok(()), |c| c(m, x))
    }

    /// Whether `fmi2Set*` may write this variable at all (in some phase).
    pub fn settable(&self) -> bool {
        match &self.access {
            Access::Real(_, s) => s.is_some(),
            Access::Integer(_, s) => s.is_some(),
            Access::Boolean(_, s) => s.is_some(),
            Access::String(_, s) => s.is_some(),
        }
    }

    /// Read the variable's current value.
    pub fn get(&self, m: &M) -> Value {
        match &self.access {
            Access::Real(g, _) => Value::Real(g(m)),
            Access::Integer(g, _) => Value::Integer(g(m)),
            Access::Boolean(g, _) => Value::Boolean(g(m)),
            Access::String(g, _) => Value::String(g(m)),
        }
    }

    fn in_range(&self, x: f64) -> bool {
        self.min.is_none_or(|lo| x >= lo) && self.max.is_none_or(|hi| x <= hi)
    }

    /// [`Variable::set`] of a Real, the per-step path: an accepted value goes straight to the
    /// setter, unless it is bit for bit the one the variable holds (then nothing is written);
    /// anything else takes the general path, which names the refusal. Whether the value
    /// changed. An unchanged value is checked like any other: its range or a model rule may
    /// have moved since it was set.
    #[inline]
    pub fn set_real_value(&self, m: &mut M, x: f64) -> Result<bool, String> {
        match &self.access {
            Access::Real(g, Some(s))
                if x.is_finite() && self.in_range(x) && self.passes_check(m, x).is_ok() =>
            {
                let changed = g(m).to_bits() != x.to_bits();
                if changed {
                    s(m, x);
                }
                Ok(changed)
            }
            _ => self.set(m, Value::Real(x)).map(|()| true),
        }
    }

    /// As [`Variable::set_real_value`], for an Integer.
    #[inline]
    pub fn set_integer_value(&self, m: &mut M, x: i32) -> Result<bool, String> {
        match &self.access {
            Access::Integer(g, Some(s)) if self.in_range(x as f64) => {
                let changed = g(m) != x;
                if changed {
                    s(m, x);
                }
                Ok(changed)
            }
            _ => self.set(m, Value::Integer(x)).map(|()| true),
        }
    }

    /// As [`Variable::set_real_value`], for a Boolean.
    #[inline]
    pub fn set_boolean_value(&self, m: &mut M, x: bool) -> Result<bool, String> {
        match &self.access {
            Access::Boolean(g, Some(s)) => {
                let changed = g(m) != x;
                if changed {
                    s(m, x);
                }
                Ok(changed)
            }
            _ => self.set(m, Value::Boolean(x)).map(|()| true),
        }
    }

    /// Check `value` against the declared type and range, then write it (the general path:
    /// Strings, and every refusal of the typed ones).
    #[cold]
    pub fn set(&self, m: &mut M, value: Value) -> Result<(), String> {
        let range = || self.range_text(|x| x.to_string()).unwrap_or_else(|| "a finite number".into());
        let in_range = |x: f64| self.in_range(x);
        let refuse =
            |shown: String| Err(format!("{} = {} is out of range: allowed {}", self.name, shown, range()));
        match (&self.access, value) {
            (Access::Real(_, Some(s)), Value::Real(x)) => {
                if !x.is_finite() || !in_range(x) {
                    return refuse(x.to_string());
                }
                self.passes_check(m, x)?;
                s(m, x);
            }
            (Access::Integer(_, Some(s)), Value::Integer(x)) => {
                if !in_range(x as f64) {
                    return refuse(x.to_string());
                }
                s(m, x);
            }
            (Access::Boolean(_, Some(s)), Value::Boolean(x)) => s(m, x),
            (Access::String(_, Some(s)), Value::String(x)) => s(m, x),
            (_, v) if self.settable() => {
                return Err(format!("{} is a {} variable, not {:?}", self.name, self.ty(), v));
            }
            _ => return Err(format!("{} cannot be set (causality {})", self.name, self.causality.as_str())),
        }
        Ok(())
    }
}

macro_rules! setter {
    ($fn:ident, $variant:ident, $t:ty) => {
        /// Make the variable writable through `set`, which stores the value so that the getter
        /// returns it (a set of the value the getter already returns writes nothing).
        pub fn $fn(mut self, set: impl Fn(&mut M, $t) + Send + Sync + 'static) -> Self {
            if let Access::$variant(_, s) = &mut self.access {
                *s = Some(Box::new(set));
            } else {
                panic!("{}: {} setter on a {} variable", self.name, stringify!($t), self.ty());
            }
            self
        }
    };
}

impl<M> Variable<M> {
    setter!(set_real, Real, f64);
    setter!(set_integer, Integer, i32);
    setter!(set_boolean, Boolean, bool);
    setter!(set_string, String, String);
}

/// Number the variables by their position in the table: unique across all types, hence unique
/// per type as FMI requires, and stable as long as the table's order is.
pub fn assign_value_references<M>(vars: &mut [Variable<M>]) {
    for (i, v) in vars.iter_mut().enumerate() {
        v.value_reference = i as u32;
    }
}

/// Check the table against the rules third-party tools enforce (FMI-CHECKLIST.md): legal
/// causality/variability/initial combinations ([`rules::legal`], the same table in FMI 2.0 and
/// 3.0), unique names, setters exactly where settable.
pub fn check_table<M>(vars: &[Variable<M>]) -> Result<(), String> {
    let mut names = std::collections::HashSet::new();
    for v in vars {
        if !names.insert(v.name.as_str()) {
            return Err(format!("variable {} is declared twice", v.name));
        }
        if !rules::legal(v.causality, v.variability, v.initial) {
            return Err(format!("variable {}: illegal causality/variability/initial combination", v.name));
        }
        if !rules::variability_fits(v.ty(), v.variability) {
            return Err(format!("variable {}: only Real variables can be continuous", v.name));
        }
        // The binary's own rule: what the master may set is what has a setter.
        let needs_setter = matches!(v.causality, Causality::Parameter | Causality::Input);
        if needs_setter != v.settable() {
            return Err(format!(
                "variable {}: a {} {} a setter",
                v.name,
                v.causality.as_str(),
                if needs_setter { "needs" } else { "must not have" }
            ));
        }
    }
    Ok(())
}
