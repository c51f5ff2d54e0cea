//! The plant cases run by both models/benches/runup.rs (`#[path]`) and models/tests/rotor_profile.rs
//! (`mod common { pub mod flagship; }`): the S11 run-up and the flagship closed loop of
//! studies/flagship.toml, case active-pins, on the models in process.

use models::controller::{Controller, ControllerInputs, ControllerParams};
use models::geometry::min_protrusion;
use models::pins::{PinBank, PinInputs, PinParams};
use models::rotor::{Rotor, RotorInputs, RotorOutputs, RotorParams};

/// The flagship's drive torque, N m.
pub const TORQUE: f64 = 0.03378703;

/// Start of ensemble member `k`: `p` with x0 moved by k 3e-8 m (32 members span a micrometre).
/// Why the start and this much: members closer than the integrator's error (rtol x gap = 5e-11
/// m) share their first impacts, so an ensemble of them is one draw of the build's numerics
/// (BENCHMARKS.md 5c); from ~1e-7 m apart they part before the first pin impacts.
pub fn member(p: RotorParams, k: usize) -> RotorParams {
    let mut p = p;
    p.q0[0] += k as f64 * 3e-8;
    p
}

/// The run-up from rest at 5 T_min of `p`, with 4 pins at 1.1 L_min if `pins` (S11), else none
/// (the no-pin case of O7).
pub fn runup_case(pins: bool, p: RotorParams) -> (Rotor, RotorInputs) {
    let p = RotorParams { pin_count: if pins { 4 } else { 0 }, ..p };
    let mut u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    if pins {
        u.protrusion[..4].fill(1.1 * min_protrusion(p.r_disc, p.r_bearing, 4));
    }
    (Rotor::new(p).expect("valid"), u)
}

/// The controller and the pin bank of the flagship, after the rotor in the study's
/// Gauss-Seidel order rotor, controller, pins.
pub struct Loop {
    ctl: Controller,
    pins: PinBank,
    inserted: bool,
}

impl Default for Loop {
    fn default() -> Loop {
        let cp = ControllerParams { f_res: [2.229047, 0.0, 0.0, 0.0], ..Default::default() };
        let ctl = Controller::new(cp).expect("valid");
        let pins = PinBank::new(PinParams::default()).expect("valid");
        let inserted = pins.outputs().inserted;
        Loop { ctl, pins, inserted }
    }
}

impl Loop {
    /// The communication step to `t` after the rotor's, whose outputs are `o`: the controller
    /// reads them, the pins its command and the pin forces; `ru` gets the new protrusions.
    pub fn step(&mut self, t: f64, o: &RotorOutputs, ru: &mut RotorInputs) {
        let ci = ControllerInputs { x: o.x, y: o.y, theta: o.theta, omega: o.omega, inserted: self.inserted };
        self.ctl.advance(t, &ci).expect("controller");
        let pi = PinInputs {
            command: self.ctl.outputs().command,
            force: o.pin_force_peak,
            // Counts stay far below i64::MAX: one slip needs an impact.
            slips: o.pin_slips.map(|n| n as i64),
            ..Default::default()
        };
        self.pins.advance(t, &pi).expect("pins");
        let po = self.pins.outputs();
        self.inserted = po.inserted;
        ru.protrusion = po.protrusion;
    }
}
