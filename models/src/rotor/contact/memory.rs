//! What the contacts remember between steps: each one's onset speed and grip.

use crate::rotor::friction::Grip;
use crate::rotor::params::NC;
use serde::{Deserialize, Serialize};

/// The located history a contact's force depends on: the restitution law's onset speed and the
/// grip of Coulomb friction with stick. One copy, the integrator's (part of an FMU snapshot),
/// which sets it at the located events; the plant reads it as passed in, so nothing mirrors it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ContactMemory {
    /// Penetration rate of each contact (wall 0, pin i at 1 + i) at its last located onset, m/s
    /// (the restitution law's v_in).
    pub onset_speed: [f64; NC],
    /// Coulomb friction with stick: the grip of each contact (see `friction.rs`).
    pub grip: [Grip; NC],
}

impl Default for ContactMemory {
    /// The integrator's start: no onset seen (the restitution law's floor speed then applies)
    /// and no grip located.
    fn default() -> Self {
        ContactMemory { onset_speed: [0.0; NC], grip: [Grip::Sign; NC] }
    }
}

impl ContactMemory {
    /// For a static evaluation, with no integrator: an infinite onset speed leaves the
    /// restitution law undamped (D = alpha / v_in = 0), and no grip is located.
    pub(crate) const UNLOCATED: ContactMemory =
        ContactMemory { onset_speed: [f64::INFINITY; NC], grip: [Grip::Sign; NC] };

    /// Whether any contact sticks (its force is then solved from the others).
    #[inline(always)]
    pub(crate) fn sticking(&self) -> bool {
        self.grip.contains(&Grip::Stick)
    }
}
