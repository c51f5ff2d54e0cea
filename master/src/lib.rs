//! A co-simulation master for FMI 2.0 and 3.0 co-simulation FMUs.
//!
//! It knows nothing about any particular model: it unpacks FMUs safely ([`archive`]), reads
//! their `modelDescription.xml` ([`model_description`]), loads their binaries ([`instance`]),
//! builds a coupled system from a TOML study file ([`study`], [`system`]), steps it with
//! Gauss-Seidel or Jacobi, records CSV (`recorder`) and a JSON summary ([`summary`]), runs
//! sweeps and ensembles in parallel ([`cases`], [`sampling`], [`sweep`]) with their statistics
//! and sensitivity indices ([`statistics`], `sensitivity`), and unit-tests one FMU alone
//! ([`harness`]). Shared pieces: positions in the user's files (`located`), TOML values as FMI
//! values (`convert`), FMI 3.0 arrays set whole (`arrays`), the stepping order (`order`)
//! and what a sweep keeps between its cases (`unpack_cache`, `kept_fmus`).

#![deny(clippy::undocumented_unsafe_blocks)]

pub(crate) mod algorithm;
pub mod archive;
pub(crate) mod arrays;
pub(crate) mod case_result;
pub mod cases;
pub(crate) mod child;
pub mod cli_args;
pub mod converge;
pub(crate) mod convert;
pub mod crash;
pub mod error;
pub(crate) mod functions3;
pub mod instance;
pub(crate) mod isolate;
pub(crate) mod kept_fmus;
pub mod load;
pub(crate) mod located;
pub mod merge;
pub mod model_description;
pub(crate) mod order;
pub mod output;
pub(crate) mod unpack_cache;

pub use error::{Error, Result};
pub mod harness;
pub(crate) mod recorder;
pub mod sampling;
pub(crate) mod sensitivity;
pub mod signal;
pub mod ssp;
pub mod statistics;
pub mod study;
pub mod summary;
pub mod sweep;
pub(crate) mod sweep_table;
pub mod system;
pub(crate) mod user_file;
