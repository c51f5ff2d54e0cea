//! Back-drive of a lead-screw stepper pin under axial impacts (docs/model.md, pin back-drive).
//!
//! # Law
//!
//! * Screw (single start, lead `l`, mean thread diameter `d_m`, thread half-angle `alpha`,
//!   friction `mu`): lead angle `tan(lambda) = l / (pi d_m)`, friction angle
//!   `phi = atan(mu / cos(alpha))`. An axial load `F` turns the screw back with the torque
//!   `T = F l eta / (2 pi)`, `eta = tan(lambda - phi) / tan(lambda)`. If `phi >= lambda` the
//!   screw is self-locking (`eta <= 0`): no axial load of any size turns it, and an impact
//!   loses no step.
//! * Motor: static torque `-T_h sin(N_r theta)`, `N_r = 2 pi / (4 step_angle)` (50 for 1.8 deg),
//!   stable equilibria every `2 pi / N_r` (4 full steps), barrier `2 T_h / N_r` between them;
//!   rotor inertia `J_m`; a Coulomb drag `T_f` (detent, bearings, the unloaded screw).
//! * An impact is short against the motor's period `2 pi sqrt(J_m / (N_r T_h))` (55 us
//!   against ~3.6 ms): the motor takes the angular impulse `L = eta l / (2 pi) * integral of F
//!   dt` at rest, then rolls over the static torque curve with the kinetic energy
//!   `K = L^2 / (2 J_m)`, losing `T_f` per radian. It crosses the m-th barrier (at `(2m - 1) pi
//!   / N_r`) iff `K > (2 T_h + (2m - 1) pi T_f) / N_r`, and settles in the well after the last one
//!   crossed: it slips by whole periods of 4 steps. With `J_1` the axial impulse at which `K`
//!   just reaches the first barrier and `beta = 2 pi T_f / (2 T_h + pi T_f)` each further
//!   barrier's extra energy relative to the first, an impact of impulse `J` slips
//!   `k = ceil(((J / J_1)^2 - 1) / beta)` periods for `J > J_1`, none otherwise.
//!
//! * Stall: the motor raises the pin against an axial load up to `F_push = 2 T_h / (d_m
//!   tan(lambda + phi))`. A pulse toward the wall issued while the load is above it is lost.
//!
//! The rotor counts the periods per pin and impact ([`SlipLaw`], given `J_1` and `beta` as its
//! parameters); the pins apply 4 steps per period once per impact, whatever the communication
//! step and the pulse clock. A pulse toward the wall is lost while the load at the communication
//! point is above `F_push` (see [`crate::pins`]); the rotor also accounts the time each pin's
//! load spent above it, found inside its steps (`pin[i].overload_time`).

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

use crate::params::{Bounds, Param, ParamError};

/// Full steps per period of the motor's static torque curve (a two-phase hybrid stepper in full
/// steps: one rotor tooth pitch is four steps).
pub const STEPS_PER_PERIOD: i64 = 4;

/// The screw and motor of a pin, as far as back-drive needs them (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Backdrive {
    /// Peak static (holding) torque of the energised motor, N m (0.3: a small 1.8 deg stepper).
    pub holding_torque: f64,
    /// Mean thread diameter d_m, m (8 mm: the seed gives a 1.25 mm lead and a 0.375 in pin).
    pub screw_diameter: f64,
    /// Thread friction coefficient mu (0.15: steel on lubricated bronze, 0.1-0.2).
    pub screw_friction: f64,
    /// Thread half-angle alpha, rad (30 deg: a metric V thread).
    pub thread_angle: f64,
    /// Motor rotor inertia J_m, kg m2 (5e-6: NEMA 17 class; the seed gives none).
    pub motor_inertia: f64,
    /// Coulomb drag torque on the motor shaft while it slips, N m (0.02: the detent torque's
    /// order; it decides how far one strong impact slips the motor).
    pub drag_torque: f64,
}

impl Default for Backdrive {
    fn default() -> Self {
        Backdrive {
            holding_torque: 0.3,
            screw_diameter: 8e-3,
            screw_friction: 0.15,
            thread_angle: PI / 6.0,
            motor_inertia: 5e-6,
            drag_torque: 0.02,
        }
    }
}

impl Backdrive {
    /// Declaration of [`Self::holding_torque`], N m.
    pub const HOLDING_TORQUE: Param = Param::new("motor.holding_torque", "N.m", Bounds::POSITIVE);
    /// Declaration of [`Self::screw_diameter`], d_m, m.
    pub const SCREW_DIAMETER: Param = Param::new("screw.diameter", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::screw_friction`], mu.
    pub const SCREW_FRICTION: Param = Param::new("screw.friction", "", Bounds::closed(0.0, 1.0));
    /// Below a right angle: the thread's flank must carry the axial load.
    pub const THREAD_ANGLE: Param = Param::new("screw.thread_angle", "rad", Bounds::closed(0.0, 1.5));
    /// Declaration of [`Self::motor_inertia`], J_m, kg m2.
    pub const MOTOR_INERTIA: Param = Param::new("motor.inertia", "kg.m2", Bounds::POSITIVE);
    /// Positive: without drag a motor kicked over one barrier would run on for ever.
    pub const DRAG_TORQUE: Param = Param::new("motor.drag_torque", "N.m", Bounds::POSITIVE);

    /// Refuse values outside their ranges.
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        Self::HOLDING_TORQUE.check(self.holding_torque)?;
        Self::SCREW_DIAMETER.check(self.screw_diameter)?;
        Self::SCREW_FRICTION.check(self.screw_friction)?;
        Self::THREAD_ANGLE.check(self.thread_angle)?;
        Self::MOTOR_INERTIA.check(self.motor_inertia)?;
        Self::DRAG_TORQUE.check(self.drag_torque)
    }

    /// Lead angle lambda, rad, for the lead `l` (m per turn).
    pub(crate) fn lead_angle(&self, lead: f64) -> f64 {
        (lead / (PI * self.screw_diameter)).atan()
    }

    /// Friction angle phi of the V thread, rad.
    pub(crate) fn friction_angle(&self) -> f64 {
        (self.screw_friction / self.thread_angle.cos()).atan()
    }

    /// Back-drive efficiency eta = tan(lambda - phi) / tan(lambda), 0 when self-locking.
    pub fn efficiency(&self, lead: f64) -> f64 {
        let lambda = self.lead_angle(lead);
        ((lambda - self.friction_angle()).tan() / lambda.tan()).max(0.0)
    }

    /// No axial load can turn the screw back (phi >= lambda).
    pub fn self_locking(&self, lead: f64) -> bool {
        self.efficiency(lead) <= 0.0
    }

    /// Rotor teeth N_r of a motor of `step_angle` (rad) per full step.
    pub fn teeth(step_angle: f64) -> f64 {
        TAU / (STEPS_PER_PERIOD as f64 * step_angle)
    }

    /// Static axial force that overcomes the holding torque, N (infinite when self-locking).
    pub(crate) fn holding_force(&self, lead: f64) -> f64 {
        TAU * self.holding_torque / (lead * self.efficiency(lead))
    }

    /// Largest axial load the motor can push the pin against, N: the holding torque against
    /// the raising torque (F d_m / 2) tan(lambda + phi); 2 pi T_h / l for an ideal screw.
    pub fn push_force(&self, lead: f64) -> f64 {
        2.0 * self.holding_torque
            / (self.screw_diameter * (self.lead_angle(lead) + self.friction_angle()).tan())
    }

    /// Period of the motor's small oscillation about an equilibrium, s: impacts much shorter
    /// than it act as impulses.
    pub fn motor_period(&self, step_angle: f64) -> f64 {
        TAU * (self.motor_inertia / (Self::teeth(step_angle) * self.holding_torque)).sqrt()
    }

    /// The law as the rotor applies it, for the screw of `lead` and a motor of `step_angle`.
    pub fn slip_law(&self, lead: f64, step_angle: f64) -> SlipLaw {
        let (th, tf) = (self.holding_torque, self.drag_torque);
        let eta = self.efficiency(lead);
        // Energy to the first barrier, drag over its half period included.
        let e1 = (2.0 * th + PI * tf) / Self::teeth(step_angle);
        let impulse =
            if eta > 0.0 { (2.0 * self.motor_inertia * e1).sqrt() * TAU / (lead * eta) } else { 0.0 };
        let force = if eta > 0.0 { self.holding_force(lead) } else { 0.0 };
        let increment = TAU * tf / (2.0 * th + PI * tf);
        SlipLaw { impulse, increment, force, energy: e1, stall: self.push_force(lead) }
    }
}

/// How many motor periods one impact slips a pin: what the rotor needs of [`Backdrive`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlipLaw {
    /// Axial impulse J_1 that just carries the motor over its first barrier, N s; 0: never
    /// (a self-locking screw).
    pub impulse: f64,
    /// beta: the energy each further barrier takes, relative to the first (> 0).
    pub increment: f64,
    /// F_h: the axial force the energised motor holds statically, N; an impact's impulse is
    /// counted above it (0: the whole impulse).
    pub force: f64,
    /// E_1: the motor's kinetic energy that just carries it over its first barrier, J; the
    /// energy an impact can give it is capped by the disc's normal kinetic energy at onset.
    pub energy: f64,
    /// F_push: the largest axial load the motor pushes the pin against, N
    /// ([`Backdrive::push_force`]). The rotor accounts the time each pin's load spends above it
    /// (`pin[i].overload_time`).
    pub stall: f64,
}

impl SlipLaw {
    /// Declaration of [`Self::impulse`], J_1, N s (0: a self-locking screw, which never slips).
    pub const IMPULSE: Param = Param::new("pin.slip_impulse", "N.s", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::increment`], beta (> 0: the count divides by it).
    pub const INCREMENT: Param = Param::new("pin.slip_increment", "", Bounds::POSITIVE);
    /// Declaration of [`Self::force`], F_h, N.
    pub const FORCE: Param = Param::new("pin.slip_force", "N", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::energy`], E_1, J (> 0: it divides the energy available).
    pub const ENERGY: Param = Param::new("pin.slip_energy", "J", Bounds::POSITIVE);
    /// Declaration of [`Self::stall`], F_push, N.
    pub const STALL: Param = Param::new("pin.stall_force", "N", Bounds::NON_NEGATIVE);

    /// Refuse values outside their ranges.
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        Self::IMPULSE.check(self.impulse)?;
        Self::INCREMENT.check(self.increment)?;
        Self::FORCE.check(self.force)?;
        Self::ENERGY.check(self.energy)?;
        Self::STALL.check(self.stall)
    }

    /// Periods slipped by one impact of axial impulse `j` above [`SlipLaw::force`], N s, that
    /// brought the kinetic energy `available` J (the disc's normal kinetic energy at its onset):
    /// the motor's energy is (j / J_1)^2 E_1, but not more than `available`.
    pub fn periods(&self, j: f64, available: f64) -> u64 {
        if self.impulse <= 0.0 || j <= self.impulse {
            return 0;
        }
        let q2 = (j / self.impulse).powi(2).min(available / self.energy);
        if q2 <= 1.0 {
            return 0;
        }
        // Saturates for an absurd impulse instead of wrapping.
        ((q2 - 1.0) / self.increment).ceil().min(1e15) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rig's screw: lambda = 2.85 deg for l = 1.25 mm, d_m = 8 mm (the notes' figure), and
    /// phi = atan(0.15 / cos 30 deg) = 9.83 deg: self-locking.
    #[test]
    fn rig_screw_is_self_locking() {
        let b = Backdrive::default();
        assert!((b.lead_angle(1.25e-3).to_degrees() - 2.848).abs() < 1e-3);
        assert!((b.friction_angle().to_degrees() - 9.826).abs() < 1e-3);
        assert!(b.self_locking(1.25e-3));
        // 2 T_h / (d_m tan(lambda + phi)) = 0.6 / (8e-3 tan 12.6741 deg) = 333.51 N.
        assert!((b.push_force(1.25e-3) - 333.51).abs() < 0.01);
        assert_eq!(b.slip_law(1.25e-3, 1.8_f64.to_radians()).periods(1e6, 1e6), 0);
    }

    /// An ideal screw (mu = 0) passes the whole load: eta = 1, F_hold = 2 pi T_h / l = 1508 N.
    #[test]
    fn ideal_screw_holding_force() {
        let b = Backdrive { screw_friction: 0.0, ..Backdrive::default() };
        assert!((b.efficiency(1.25e-3) - 1.0).abs() < 1e-12);
        assert!((b.holding_force(1.25e-3) - 2.0 * PI * 0.3 / 1.25e-3).abs() < 1e-9);
        assert!((b.push_force(1.25e-3) - 2.0 * PI * 0.3 / 1.25e-3).abs() < 1e-9);
        // N_r = 50, T_m = 2 pi sqrt(5e-6 / 15) = 3.63 ms.
        assert!((Backdrive::teeth(1.8_f64.to_radians()) - 50.0).abs() < 1e-9);
        assert!((b.motor_period(1.8_f64.to_radians()) - 3.6276e-3).abs() < 1e-6);
    }
}
