//! The contact laws, one file each, and the contact memory they read.
//!
//! * `law.rs`: what a law provides ([`NormalLaw`]: normal force, its rate and slopes, energy,
//!   onset cap), and what the laws share;
//! * `linear.rs`: the spring-dashpot (`contact.law = 0`);
//! * `restitution.rs`: Hunt-Crossley with exact restitution (`contact.law = 1`; Hertz's n = 1.5
//!   is its exponent, from `pin.stiffness = 1`);
//! * `memory.rs`: each contact's onset speed and grip, kept by the integrator.
//!
//! [`Law`] holds the law the parameters chose, so that the plant and the integrator call it
//! instead of matching on [`ContactLaw`]: a new law is a file and one variant here.

mod law;
mod linear;
mod memory;
mod restitution;

pub(crate) use law::{NormalLaw, Slopes};
pub(crate) use memory::ContactMemory;
pub use restitution::restitution_of_alpha;

use super::params::{ContactLaw, ContactParams};
use linear::Linear;
use restitution::Restitution;

/// The normal-force law of one kind of contact (the wall, or the pins), with its constants.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Law {
    /// `contact.law = 0`.
    Linear(Linear),
    /// `contact.law = 1`.
    Restitution(Restitution),
}

/// Calls the same method on whichever law `$law` holds: the one dispatch over the laws.
macro_rules! dispatch {
    ($law:expr, $l:ident => $call:expr) => {
        match $law {
            Law::Linear($l) => $call,
            Law::Restitution($l) => $call,
        }
    };
}

impl Law {
    /// The law `law` with the constants `c` of one kind of contact, on the disc's mass `m`.
    pub(crate) fn new(law: ContactLaw, c: &ContactParams, m: f64) -> Law {
        match law {
            ContactLaw::Linear => Law::Linear(Linear::new(c.k, c.zeta, m)),
            ContactLaw::Restitution => Law::Restitution(Restitution::new(c.k, c.n, c.e, m)),
        }
    }
}

impl NormalLaw for Law {
    #[inline(always)]
    fn at_onset(self, v_in: f64) -> Self {
        match self {
            Law::Linear(l) => Law::Linear(l.at_onset(v_in)),
            Law::Restitution(l) => Law::Restitution(l.at_onset(v_in)),
        }
    }

    #[inline(always)]
    fn remembers_onset(&self) -> bool {
        dispatch!(self, l => l.remembers_onset())
    }

    #[inline(always)]
    fn exponent(&self) -> f64 {
        dispatch!(self, l => l.exponent())
    }

    #[inline(always)]
    fn normal(&self, delta: f64, ddot: f64) -> (f64, f64) {
        dispatch!(self, l => l.normal(delta, ddot))
    }

    #[inline(always)]
    fn rate(&self, delta: f64, ddot: f64, ddot2: f64, fe: f64) -> f64 {
        dispatch!(self, l => l.rate(delta, ddot, ddot2, fe))
    }

    #[inline(always)]
    fn slopes(&self, delta: f64, ddot: f64) -> Slopes {
        dispatch!(self, l => l.slopes(delta, ddot))
    }

    #[inline(always)]
    fn energy(&self, delta: f64) -> f64 {
        dispatch!(self, l => l.energy(delta))
    }

    #[inline]
    fn onset_cap(&self, m: f64, v: f64) -> f64 {
        dispatch!(self, l => l.onset_cap(m, v))
    }

    #[inline(always)]
    fn past_release(&self, delta: f64, ddot: f64) -> Option<f64> {
        dispatch!(self, l => l.past_release(delta, ddot))
    }
}
