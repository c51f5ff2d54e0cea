//! The rotor-bearing plant: a Jeffcott/Laval disc with unbalance and a spin degree of freedom in a
//! retainer bearing with up to 8 radial pins (docs/model.md, plant), and its integrator.
//!
//! [`Rotor`] holds the whole state (mechanical state, dissipated/input work, integrator state,
//! contact set, counters), so `Clone` and serde give an exact FMU snapshot: a restored copy advanced
//! with the same inputs reproduces the original bit-for-bit.

mod contact;
mod dynamics;
mod friction;
mod hertz;
mod integrator;
mod params;

pub use contact::restitution_of_alpha;
pub use dynamics::{angular_momentum, contact_forces, energy, penetrations, rhs, whirl_rate, ContactSum};
pub use friction::Grip;
pub use hertz::Hertz;
pub use integrator::{Method, SolverStats, DEFAULT_MAX_STEPS};
pub use params::{
    ContactLaw, ContactNames, ContactParams, DriveMode, FrictionLaw, PinStiffness, RotorInputs, RotorParams,
    MAX_STEPS,
};

use crate::params::ParamError;
use crate::pins::MAX_PINS;
use dynamics::{Plant, NY};
use integrator::Integrator;
use serde::{Deserialize, Serialize};

/// Outputs at the current time (for the inputs given to [`Rotor::outputs`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RotorOutputs {
    /// Disc centre B, x, m (from the bearing centre O).
    pub x: f64,
    /// Disc centre B, y, m.
    pub y: f64,
    /// Velocity of B, x, m/s.
    pub vx: f64,
    /// Velocity of B, y, m/s.
    pub vy: f64,
    /// Radius |r_B|, m.
    pub r: f64,
    /// Shaft angle theta, rad: the mass centre is at C = B + eps e(theta).
    pub theta: f64,
    /// Spin speed omega, rad/s.
    pub omega: f64,
    /// Disc penetrates the wall now.
    pub wall_contact: bool,
    /// Wall normal force magnitude, N.
    pub wall_force: f64,
    /// Wall friction force along t = z x n (n from the disc centre to the wall), N.
    pub wall_friction: f64,
    /// Axial (normal) force on each pin, N.
    pub pin_force: [f64; MAX_PINS],
    /// Contact onsets with the wall so far.
    pub impacts_wall: u64,
    /// Contact onsets with any pin so far.
    pub impacts_pins: u64,
    /// E of docs/model.md, energy (kinetic + shaft + contact spring), J.
    pub energy: f64,
    /// Work dissipated by the damper, contact damping and friction so far, J.
    pub dissipated: f64,
    /// Angular momentum about the bearing centre L_O, kg m^2/s.
    pub angular_momentum: f64,
    /// Drive torque acting now, N m.
    pub drive_torque: f64,
    /// Contact onsets on each pin so far.
    pub pin_impacts: [u64; MAX_PINS],
    /// Peak normal force of each pin during the last `advance` call, N (spring part K delta_max:
    /// at the deepest point of an impact the penetration rate, hence the damper force, is zero).
    pub pin_force_peak: [f64; MAX_PINS],
    /// Peak wall normal force during the last `advance` call, N (k_w delta_max).
    pub wall_force_peak: f64,
    /// Normal impulse of each pin's finished impacts since the start, N s.
    pub pin_impulse: [f64; MAX_PINS],
    /// Motor periods each pin's finished impacts slipped it since the start (docs/model.md,
    /// pin back-drive).
    pub pin_slips: [u64; MAX_PINS],
    /// Time each pin's normal force spent above the stall load `pin.stall_force` since the
    /// start, s (docs/model.md, pin back-drive).
    pub pin_overload: [f64; MAX_PINS],
    /// Work done by the drive and the external load so far, J (E + dissipated - work_in = E(0)).
    pub work_in: f64,
    /// Time in wall contact since the start (sum of the located onset-to-release intervals), s.
    pub wall_contact_time: f64,
    /// Time in pin contact since the start, summed over the pins (two pins touched at once
    /// count twice), s.
    pub pin_contact_time: f64,
    /// Largest radius |r_B| since the start, m (over the dense output, not only at
    /// communication points).
    pub r_max: f64,
    /// Whirl angle travelled by the disc centre since the start, either way, rad.
    pub whirl_travel: f64,
    /// Largest wall normal force since the start, N.
    pub wall_force_max: f64,
    /// Largest normal force on any pin since the start, N.
    pub pin_force_max: f64,
    /// Hertz peak contact pressure of `pin_force_max` on the tip and rim geometry, Pa.
    pub pin_pressure_max: f64,
    /// `pin_pressure_max` over the pressure of first yield, 1.60 Y: above 1 the contact yields.
    pub pin_yield_ratio: f64,
    /// Time of the first wall contact, s; -1 before it.
    pub wall_first_contact: f64,
}

/// The plant with its integrator.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Rotor {
    params: RotorParams,
    t: f64,
    y: [f64; NY],
    integ: Integrator,
    contacts: bool,
    /// The inputs of the last `advance` call (the integrator's FSAL across calls holds for them).
    inputs: RotorInputs,
    /// The plant of the last successful call, for `inputs` (derived data: not in a snapshot).
    #[serde(skip)]
    cache: Option<Plant>,
}

impl Rotor {
    /// Validates the parameters; state = q0, t = 0.
    pub fn new(params: RotorParams) -> Result<Rotor, ParamError> {
        params.validate()?;
        let q = params.q0;
        let mut integ = Integrator::default();
        integ.r_max = q[0].hypot(q[1]);
        let y = [q[0], q[1], q[2], q[3], q[4], q[5], 0.0, 0.0];
        Ok(Rotor { params, t: 0.0, y, integ, contacts: true, inputs: RotorInputs::default(), cache: None })
    }

    /// Check a rotor that did not come from [`Rotor::new`] (a restored FMU state) with the rules
    /// of [`Rotor::new`]: valid parameters, and a finite time and state.
    pub fn validate(&self) -> Result<(), String> {
        self.params.validate().map_err(|e| e.to_string())?;
        // The next call trusts the inputs kept if they come again (see `advance_with`).
        self.inputs.validate(&self.params).map_err(|e| e.to_string())?;
        if !(self.t.is_finite() && self.y.iter().all(|v| v.is_finite())) {
            return Err("rotor: the state holds a non-finite time or state".into());
        }
        self.integ.validate(self.params.r_bearing)
    }

    /// Parameters in use.
    pub fn params(&self) -> &RotorParams {
        &self.params
    }

    /// Current time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// (x, y, theta, vx, vy, omega).
    pub fn state(&self) -> [f64; 6] {
        [self.y[0], self.y[1], self.y[2], self.y[3], self.y[4], self.y[5]]
    }

    /// Start time.
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
    }

    /// Overwrite the mechanical state (e.g. to reverse velocities); work accounts are kept.
    pub fn set_state(&mut self, q: [f64; 6]) {
        self.y[..6].copy_from_slice(&q);
        self.integ.r_max = self.integ.r_max.max(q[0].hypot(q[1]));
    }

    /// Work dissipated so far, J.
    pub fn dissipated(&self) -> f64 {
        self.y[6]
    }

    /// Work put in by the drive and the load so far, J.
    pub fn work_in(&self) -> f64 {
        self.y[7]
    }

    /// Stepper currently in use.
    pub fn method(&self) -> Method {
        self.integ.method
    }

    /// Bound on internal steps per [`Rotor::advance`] call (default [`DEFAULT_MAX_STEPS`]).
    pub fn set_max_steps(&mut self, n: u64) {
        self.integ.max_steps = n.max(1);
    }

    /// Switch all contact evaluation off (the plain Jeffcott rotor; for the bit-for-bit check that
    /// the contact code leaves contact-free runs untouched).
    pub fn set_contacts_enabled(&mut self, on: bool) {
        self.contacts = on;
        self.integ.end = None;
        self.integ.ahead = None;
        self.cache = None;
    }

    /// The plant of these inputs (the contact memory stays the integrator's: nothing to copy).
    fn plant(&self, inputs: &RotorInputs) -> Plant {
        let mut p = Plant::new(&self.params, inputs);
        p.contacts = self.contacts;
        p
    }

    /// Integrate with inputs held constant from [`Rotor::time`] to exactly `t_end`, adaptive and
    /// error-controlled, locating contact onset and release (see `integrator/`). In prescribed
    /// mode omega is first set to `speed_set` (the kinetic-energy jump is booked as input work).
    /// Fails (state left at the last accepted step) on invalid inputs, `t_end` before the current
    /// time, step-size underflow, NaN, or more than the internal step bound in this call.
    pub fn advance(&mut self, t_end: f64, inputs: &RotorInputs) -> Result<(), String> {
        self.advance_with(t_end, inputs)
    }

    /// [`Rotor::advance`], then [`Rotor::outputs`] at `t_end`, building the plant once.
    pub fn step(&mut self, t_end: f64, inputs: &RotorInputs) -> Result<RotorOutputs, String> {
        let mut out = RotorOutputs::default();
        self.step_into(t_end, inputs, &mut out)?;
        Ok(out)
    }

    /// [`Rotor::step`] with the outputs written in place (an FMU's step: they are some 500
    /// bytes, and a copy per step showed in its profile). `out` is left as it was on failure.
    pub fn step_into(
        &mut self,
        t_end: f64,
        inputs: &RotorInputs,
        out: &mut RotorOutputs,
    ) -> Result<(), String> {
        self.advance_with(t_end, inputs)?;
        self.outputs_of(self.cache.as_ref().expect("kept by advance_with"), out);
        Ok(())
    }

    /// Advances, keeping the plant of these inputs in `cache`.
    fn advance_with(&mut self, t_end: f64, inputs: &RotorInputs) -> Result<(), String> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(format!("rotor: cannot advance from t = {} to t = {}", self.t, t_end));
        }
        // The last call's plant and its last f serve while the inputs stay (the common case:
        // a pin or the drive changes now and then, the communication steps go on every
        // millisecond). The inputs kept were validated when they came.
        if *inputs != self.inputs {
            inputs.validate(&self.params).map_err(|e| e.to_string())?;
            self.integ.end = None;
            self.integ.ahead = None;
            self.inputs = *inputs;
            self.cache = None;
        }
        // Used in place: the plant is some 500 bytes, worth not moving twice per call.
        if self.cache.is_none() {
            self.cache = Some(self.plant(inputs));
        }
        let plant = self.cache.as_ref().expect("set above");
        if self.params.drive_mode == DriveMode::Prescribed && self.y[5] != inputs.speed_set {
            let e0 = plant.energy(&self.y);
            self.y[5] = inputs.speed_set;
            self.y[7] += plant.energy(&self.y) - e0;
        }
        if t_end > self.t {
            let (rtol, atol) = (self.params.rtol, self.params.atol);
            // The plant is only read (the contact memory is the integrator's), so a failed call
            // leaves it fit for the next.
            self.integ.advance(plant, rtol, atol, &mut self.t, &mut self.y, t_end)?;
        }
        Ok(())
    }

    /// Outputs at the current state for these inputs (pin forces depend on the protrusions).
    pub fn outputs(&self, inputs: &RotorInputs) -> RotorOutputs {
        let mut out = RotorOutputs::default();
        self.outputs_of(&self.plant(inputs), &mut out);
        out
    }

    fn outputs_of(&self, plant: &Plant, out: &mut RotorOutputs) {
        let q = &self.y;
        let sc = self.integ.end_angle(q).unwrap_or_else(|| q[2].sin_cos());
        // sqrt, not hypot: radii of millimetres cannot overflow, and hypot is 5x the cost.
        let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
        let c = plant.contact_sum_sc(q, sc, &self.integ.memory);
        let pin_force_max = self.integ.force_max[1..].iter().fold(0.0, |a: f64, &b| a.max(b));
        let pin_pressure_max = self.params.hertz.peak_pressure(pin_force_max, self.params.r_disc);
        *out = RotorOutputs {
            x: q[0],
            y: q[1],
            vx: q[3],
            vy: q[4],
            r,
            theta: q[2],
            omega: q[5],
            wall_contact: self.contacts && r > self.params.gap(),
            wall_force: c.wall_normal,
            wall_friction: c.wall_friction,
            pin_force: c.pin_normal,
            impacts_wall: self.integ.impacts_wall,
            impacts_pins: self.integ.impacts_pins,
            energy: plant.energy_sc(q, sc),
            dissipated: q[6],
            angular_momentum: plant.angular_momentum_sc(q, sc),
            drive_torque: plant.drive_torque_sc(q, &c, sc),
            pin_impacts: std::array::from_fn(|i| self.integ.impacts[1 + i]),
            pin_force_peak: std::array::from_fn(|i| plant.spring_force(1 + i, self.integ.peak[1 + i])),
            wall_force_peak: plant.spring_force(0, self.integ.peak[0]),
            pin_impulse: std::array::from_fn(|i| self.integ.impulse[1 + i]),
            pin_slips: std::array::from_fn(|i| self.integ.slips[1 + i]),
            pin_overload: std::array::from_fn(|i| self.integ.overload[1 + i]),
            work_in: q[7],
            wall_contact_time: self.integ.contact_time[0],
            pin_contact_time: self.integ.contact_time[1..].iter().sum(),
            r_max: self.integ.r_max,
            whirl_travel: self.integ.whirl_travel,
            wall_force_max: self.integ.force_max[0],
            pin_force_max,
            pin_pressure_max,
            pin_yield_ratio: self.params.hertz.yield_ratio(pin_pressure_max),
            wall_first_contact: self.integ.first_wall,
        };
    }

    /// The integrator's cumulative counters.
    pub fn stats(&self) -> SolverStats {
        self.integ.stats
    }

    /// The grip of contact `j` (wall 0, pin i at 1 + i) as the integrator located it
    /// (`friction.law = 1`; [`Grip::Sign`] out of contact and with the regularised law).
    pub fn grip(&self, j: usize) -> Grip {
        self.integ.memory.grip[j]
    }
}
