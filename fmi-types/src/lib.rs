//! What FMI 2.0 and FMI 3.0 mean alike by a variable: its `causality`, `variability` and
//! `initial` attributes, the four value types this project moves, and the rules that tie them
//! together (which combinations are legal, which carry a `start` value, which are initial
//! unknowns).
//!
//! The two versions spell these the same way in `modelDescription.xml` (FMI 3.0 adds
//! `structuralParameter`, which no FMU here declares) and state the same combination tables
//! (FMI 2.0 section 2.2.7, FMI 3.0 section 2.4.7.4). So they live once, below both ABI crates
//! (`fmi2-abi`, `fmi3-abi`) and the version-neutral model interface (`fmu-model`). What differs
//! per version (the C types, the calling sequence, which variable may be set in which state) is
//! each ABI crate's own; the macros they declare their state machines with are here
//! ([`phase_set!`], [`calling_sequence!`]).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod attribute_rules;
mod attributes;
mod calling_sequence;
mod value;

pub use attributes::{Causality, Initial, Variability};
pub use value::{BaseType, Value};
