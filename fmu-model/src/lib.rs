//! The version-neutral model interface of an FMU: what a Rust model declares once, and each FMI
//! version's glue (`fmi2-export`, `fmi3-export`) exports.
//!
//! A model implements [`Model`]: its variable table ([`Variable`], one declaration per variable,
//! with the accessors that read and write it; [`field!`], [`param!`] and [`declared!`] write the
//! common ones), initialization and `do_step`. What the glues share sits here too: the checked
//! table and its units ([`table`], [`units`]), the instantiation token ([`token`]), the FMU-state
//! snapshot ([`Core`], [`snapshot`], [`states`]), log categories ([`log`]), the documentation page
//! and the archive writer ([`documentation`], [`pack`]), and the C arguments both glues read
//! ([`c_args`], the crate's only `unsafe`).
//!
//! The split follows the Reference FMUs: `model.c` knows nothing of the FMI version, and
//! `fmi2Functions.c`/`fmi3Functions.c` hold the calling sequence. Here the model knows nothing of
//! the C ABI either; the glue knows nothing of the model's physics.
#![deny(unsafe_code, missing_docs)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod c_args;
pub mod core;
pub mod documentation;
mod field;
pub mod log;
pub mod pack;
pub mod snapshot;
pub mod states;
pub mod table;
pub mod token;
pub mod units;
pub mod variable;

pub use crate::core::Core;
pub use fmi_types::{attribute_rules, BaseType, Causality, Initial, Value, Variability};
pub use variable::{Access, Type, Variable};

/// Static facts about a model that go into `modelDescription.xml`.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    /// `modelIdentifier`: the binary's file name and the `.fmu`'s base name.
    pub identifier: &'static str,
    /// `modelName`.
    pub name: &'static str,
    /// `description`.
    pub description: &'static str,
    /// The model's own version (`version` attribute); part of the GUID.
    pub version: &'static str,
    /// `author`.
    pub author: &'static str,
    /// `DefaultExperiment`.
    pub start_time: f64,
    /// `DefaultExperiment`'s stop time.
    pub stop_time: f64,
    /// `DefaultExperiment`'s step size.
    pub step_size: f64,
    /// `canHandleVariableCommunicationStepSize`: true only if every step size gives the same
    /// trajectory at common instants.
    pub variable_step: bool,
}

/// A co-simulation model. The FMU's whole state is `Self`: cloning it is a snapshot
/// (get FMU state), serializing it is serialize FMU state.
pub trait Model: Clone + Send + serde::Serialize + serde::de::DeserializeOwned + 'static {
    /// What goes into `modelDescription.xml` besides the variables.
    const INFO: ModelInfo;

    /// Version of the serialized state's layout ([`snapshot`]): bump it when the
    /// model's fields change, so a blob from an older build is refused instead of misread.
    const STATE_VERSION: u32 = 1;

    /// A fresh instance with every parameter at its default (instantiate, reset).
    fn new() -> Self;

    /// The variable table: the only declaration of the FMU's interface. Value references must
    /// be unique per type ([`variable::assign_value_references`] numbers them by position).
    fn variables() -> Vec<Variable<Self>>;

    /// The start of the experiment (`fmi2SetupExperiment`, `fmi3EnterInitializationMode`): the
    /// master's relative tolerance when it defines one (`toleranceDefined`), for a model with an error-controlled integrator to use. Called
    /// before the master sets parameters, so a tolerance parameter it sets afterwards takes
    /// precedence. Default: ignored (a model without an integrator has no use for it).
    fn setup_experiment(&mut self, tolerance: Option<f64>) {
        let _ = tolerance;
    }

    /// Exit initialization mode: check the parameters as a whole and build what depends on
    /// them. An `Err` names the variable and its allowed range.
    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String>;

    /// Advance from `time` by `step` (> 0), landing exactly on `time + step`, with the inputs
    /// held at their current values.
    fn do_step(&mut self, time: f64, step: f64) -> Result<(), String>;

    /// Check a model restored from a serialized FMU state with the rules it was built under
    /// (those of `exit_initialization`): a blob with a correct checksum can still carry values
    /// the model would have refused (a negative mass), and must not run. An `Err` names the
    /// variable and its allowed range. Default: nothing to check.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    /// Bring outputs up to date after inputs or parameters changed (called lazily before a
    /// get that follows a set that changed a value). The outputs must be a
    /// function of the model's values: a set that changes none of them does not call this
    /// again. Default: outputs are always current.
    fn update_outputs(&mut self) -> Result<(), String> {
        Ok(())
    }
}
