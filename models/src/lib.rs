//! Physics and logic of the active-pin safety bearing, as plain Rust.
//!
//! Nothing here knows about FMI: the FMU crates map their variables onto these types.
//! Units are SI throughout (m, kg, s, rad, N).
#![forbid(unsafe_code)]

pub mod backdrive;
pub mod controller;
pub mod geometry;
pub mod params;
pub mod pins;
pub mod rotor;
