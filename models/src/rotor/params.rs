//! Parameters and inputs of the rotor-bearing plant, their defaults (docs/model.md, parameters and defaults) and validation.

use super::hertz::{Hertz, PIN_DIAMETER, PIN_E};
use crate::backdrive::SlipLaw;
use crate::geometry::within_gap;
use crate::params::{check, Bounds, Choice, Indexed, Param, ParamError};
use crate::pins::MAX_PINS;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the drive torque T_a is produced.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DriveMode {
    /// T_a = input `drive.torque`.
    Torque,
    /// Inverter-fed motor: T_a = gain (speed_set - omega), clipped to +-torque_max.
    Speed,
    /// Kinematic spin: omega is held exactly at `speed_set` (theta_ddot = 0); T_a is whatever
    /// torque that takes (reported as `drive_torque`, its work is booked as input). Used by the
    /// oracles that prescribe the spin (O1, O7b, O9).
    Prescribed,
}

/// Normal-force law of the wall and pin contacts (`contact.law`; see `contact/linear.rs` and
/// `contact/restitution.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactLaw {
    /// 0: linear spring-dashpot N = max(0, k delta + c delta_dot), c = 2 zeta sqrt(k m)
    /// (docs/model.md, contacts).
    #[default]
    Linear,
    /// 1: Hunt-Crossley N = max(0, k delta^n (1 + D delta_dot)) with D = alpha(e) / v_in, v_in the
    /// penetration rate at the contact's onset: a head-on impact rebounds with restitution e
    /// for every n, k and m. `zeta` is not used.
    Restitution,
}

/// Tangential law of the wall and pin contacts (`friction.law`; see `friction.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrictionLaw {
    /// 0: regularised Coulomb f = -mu N v_t / sqrt(v_t^2 + v_reg^2): a rolling disc creeps at
    /// |v_t| ~ v_reg |f| / (mu N), and the creep is stiff (docs/model.md, contact stiffness).
    #[default]
    Regularised,
    /// 1: Coulomb with stick: f = -mu N sgn(v_t) while slipping; while sticking (rolling
    /// without slip) f is the force that keeps v_t = 0, as long as |f| <= mu N. The switches
    /// are located as events. `v_reg` is not used.
    Stick,
}

impl Choice for DriveMode {
    const NAME: &'static str = "drive.mode";
    const ALL: &'static [(Self, &'static str)] = &[
        (Self::Torque, "torque input"),
        (Self::Speed, "speed-controlled motor"),
        (Self::Prescribed, "prescribed spin"),
    ];
}

impl Choice for FrictionLaw {
    const NAME: &'static str = "friction.law";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Regularised, "regularised Coulomb"), (Self::Stick, "Coulomb with stick")];
}

impl Choice for ContactLaw {
    const NAME: &'static str = "contact.law";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Linear, "linear spring-dashpot"), (Self::Restitution, "Hunt-Crossley with restitution")];
}

/// Where the pins' normal-force constants come from (`pin.stiffness`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PinStiffness {
    /// 0: `pin.k` and `pin.n` as given.
    #[default]
    Given,
    /// 1: Hertz: K from the tip and rim radii and the elastic constants, n = 1.5 (`hertz.rs`);
    /// needs `contact.law` 1, whose force is K δ^n (1 + D δ').
    Hertz,
}

impl Choice for PinStiffness {
    const NAME: &'static str = "pin.stiffness";
    const ALL: &'static [(Self, &'static str)] = &[
        (Self::Given, "pin.k and pin.n as given"),
        (Self::Hertz, "Hertz from geometry, n = 1.5 (contact.law 1)"),
    ];
}

/// One kind of contact (wall or pins): normal law constants and Coulomb friction mu.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Penalty stiffness: N/m for the linear law and for n = 1, N/m^n otherwise.
    pub k: f64,
    /// Damping ratio of the linear law (c = 2 zeta sqrt(k m)).
    pub zeta: f64,
    /// Coulomb friction coefficient.
    pub mu: f64,
    /// Coefficient of restitution of the restitution law, (0, 1].
    pub e: f64,
    /// Force exponent n of the restitution law, [1, 3] (1.5: Hertz point contact).
    pub n: f64,
}

/// Physical and numerical parameters of the plant. Field comments give the FMU variable names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotorParams {
    /// `m`: disc mass, kg.
    pub m: f64,
    /// `R_d`: disc radius, m.
    pub r_disc: f64,
    /// `R_b`: retainer bearing (wall) radius, m.
    pub r_bearing: f64,
    /// `eps`: unbalance, distance from the geometric centre B to the mass centre C, m.
    pub eps: f64,
    /// `k1`: shaft stiffness, N/m.
    pub k1: f64,
    /// `c1`: external viscous damping at B, N s/m.
    pub c1: f64,
    /// `I`: polar moment of inertia about the mass centre C, kg m^2.
    pub inertia: f64,
    /// `contact.law`: normal-force law of every contact.
    pub contact_law: ContactLaw,
    /// `wall.k`, `wall.zeta`, `wall.mu`, `wall.e`, `wall.n`.
    pub wall: ContactParams,
    /// `pin.k`, `pin.zeta`, `pin.mu`, `pin.e`, `pin.n` (all pins alike).
    pub pin: ContactParams,
    /// `pin.count`: number of pins, 0..=8.
    pub pin_count: usize,
    /// `pin[i].angle` (i = 1..8), rad, counter-clockwise from +x. Entries beyond `pin_count` are unused.
    pub pin_angles: [f64; MAX_PINS],
    /// `pin.stiffness`: where the pins' K and n come from.
    pub pin_stiffness: PinStiffness,
    /// The Hertz geometry and materials of pin tip and rim: the stiffness of `pin.stiffness` 1,
    /// and the contact pressure of `pin.pressure_max` whatever the stiffness.
    pub hertz: Hertz,
    /// `pin.slip_impulse`, `pin.slip_increment`: the motor periods an impact slips a pin
    /// (docs/model.md, pin back-drive), counted per pin as `pin[i].slips`.
    pub slip: SlipLaw,
    /// `friction.law`: tangential law of every contact.
    pub friction_law: FrictionLaw,
    /// `v_reg`: friction regularisation speed, m/s (s(v) = v / sqrt(v^2 + v_reg^2); friction.law 0).
    pub v_reg: f64,
    /// `drive.mode`.
    pub drive_mode: DriveMode,
    /// `drive.gain`: speed-mode gain, N m per rad/s.
    pub drive_gain: f64,
    /// `drive.torque_max`: speed-mode torque limit, N m.
    pub drive_torque_max: f64,
    /// `drive.torque_ratio`: torque mode, a drive torque of this many T_min ([`RotorParams::t_min`])
    /// added to the input `drive.torque`, so that a study can state the drive relative to the
    /// run-up's minimum whatever the unbalance and inertia (0: the input alone).
    pub drive_torque_ratio: f64,
    /// `rtol`: relative tolerance of the integrator.
    pub rtol: f64,
    /// `atol`: absolute tolerance on x, y in m; the other states use it scaled (see integrator/mod.rs, `ATOL_SCALE`).
    pub atol: f64,
    /// `x0, y0, theta0, vx0, vy0, omega0`: initial state.
    pub q0: [f64; 6],
}

/// Number of contacts (and of their switching functions): index 0 is the wall, 1 + i is pin i.
pub(crate) const NC: usize = 1 + MAX_PINS;

/// `max_steps`: the bound on internal integrator steps per communication step
/// ([`super::Rotor::set_max_steps`]), an fmi2Integer parameter of the FMU.
pub const MAX_STEPS: Param = Param::new("max_steps", "", Bounds::closed(1.0, f64::INFINITY));

/// Default pin stiffness K_p = E A / L with the elastic length equal to the Appendix-A insertion
/// 1.1 L_min (docs/model.md, contact stiffness: 8.1501e9 N/m).
pub(crate) fn default_pin_stiffness() -> f64 {
    let a = PI * PIN_DIAMETER * PIN_DIAMETER / 4.0;
    PIN_E * a / (1.1 * crate::geometry::min_protrusion(0.05, 0.055, 4))
}

impl Default for RotorParams {
    /// Appendix A of the seed (docs/model.md, parameters and defaults).
    ///
    /// Numerics: rtol = 1e-8 and atol = 1e-11 m are the reference implementation's values
    /// (docs/model.md, oracles); the convergence tests show the oracles hold from rtol 1e-7 down.
    /// Speed mode: gain 0.05 N m s/rad (spin time constant I/gain = 62 ms), limit 0.05 N m (7.4 T_min).
    fn default() -> Self {
        let m = 2.46;
        let r_disc = 0.050;
        RotorParams {
            m,
            r_disc,
            r_bearing: 0.055,
            eps: 1.0e-3,
            k1: 482.54,
            c1: 0.012,
            inertia: m * r_disc * r_disc / 2.0,
            contact_law: ContactLaw::Linear,
            // e = 1, n = 1: the restitution law's defaults are the linear law's (undamped).
            wall: ContactParams { k: 1e8, zeta: 0.0, mu: 0.56, e: 1.0, n: 1.0 },
            pin: ContactParams { k: default_pin_stiffness(), zeta: 0.0, mu: 0.08, e: 1.0, n: 1.0 },
            pin_count: 4,
            pin_angles: [0.0, PI / 2.0, PI, 1.5 * PI, 0.0, 0.0, 0.0, 0.0],
            pin_stiffness: PinStiffness::Given,
            hertz: Hertz::default(),
            // The pins' default screw and motor (the rig's: self-locking).
            slip: crate::pins::PinParams::default().slip_law(),
            friction_law: FrictionLaw::Regularised,
            v_reg: 1e-3,
            drive_mode: DriveMode::Torque,
            drive_gain: 0.05,
            drive_torque_max: 0.05,
            drive_torque_ratio: 0.0,
            rtol: 1e-8,
            atol: 1e-11,
            q0: [0.0; 6],
        }
    }
}

/// The five parameters of one kind of contact, `<kind>.k`, `.zeta`, `.mu`, `.e`, `.n`.
pub struct ContactNames {
    /// `<kind>.k`: [`ContactParams::k`], declared in N/m (the unit for n = 1; N/m^n otherwise).
    pub k: Param,
    /// `<kind>.zeta`: [`ContactParams::zeta`], [0, 10].
    pub zeta: Param,
    /// `<kind>.mu`: [`ContactParams::mu`], [0, 10].
    pub mu: Param,
    /// `<kind>.e`: [`ContactParams::e`], (0, 1].
    pub e: Param,
    /// `<kind>.n`: [`ContactParams::n`], [1, 3].
    pub n: Param,
}

impl ContactNames {
    const fn of(
        k: &'static str,
        zeta: &'static str,
        mu: &'static str,
        e: &'static str,
        n: &'static str,
    ) -> Self {
        ContactNames {
            k: Param::new(k, "N/m", Bounds::NON_NEGATIVE),
            zeta: Param::new(zeta, "1", Bounds::closed(0.0, 10.0)),
            mu: Param::new(mu, "1", Bounds::closed(0.0, 10.0)),
            e: Param::new(e, "1", Bounds::positive_up_to(1.0)),
            n: Param::new(n, "1", Bounds::closed(1.0, 3.0)),
        }
    }
}

impl ContactParams {
    fn validate(&self, names: &ContactNames) -> Result<(), ParamError> {
        names.k.check(self.k)?;
        names.zeta.check(self.zeta)?;
        names.mu.check(self.mu)?;
        names.e.check(self.e)?;
        names.n.check(self.n)
    }
}

/// The plant's parameters as data: FMU name, unit and static range of each (docs/model.md,
/// parameters and defaults). `validate` checks them; the rotor FMU declares them.
impl RotorParams {
    /// The pins' contact constants in effect: as given, or K and n = 1.5 from Hertz.
    pub(crate) fn pin_contact(&self) -> ContactParams {
        match self.pin_stiffness {
            PinStiffness::Given => self.pin.clone(),
            PinStiffness::Hertz => {
                ContactParams { k: self.hertz.stiffness(self.r_disc), n: 1.5, ..self.pin.clone() }
            }
        }
    }

    /// Declaration of [`Self::m`], kg.
    pub const M: Param = Param::new("m", "kg", Bounds::POSITIVE);
    /// Declaration of [`Self::r_disc`], m.
    pub const R_D: Param = Param::new("R_d", "m", Bounds::POSITIVE);
    /// Also > R_d (checked in `validate`).
    pub const R_B: Param = Param::new("R_b", "m", Bounds::POSITIVE);
    /// Also < R_d (checked in `validate`).
    pub const EPS: Param = Param::new("eps", "m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::k1`], N/m.
    pub const K1: Param = Param::new("k1", "N/m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::c1`], N s/m.
    pub const C1: Param = Param::new("c1", "N.s/m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::inertia`], kg m^2.
    pub const I: Param = Param::new("I", "kg.m2", Bounds::POSITIVE);
    /// Declarations of [`Self::wall`]: `wall.k`, `.zeta`, `.mu`, `.e`, `.n`.
    pub const WALL: ContactNames = ContactNames::of("wall.k", "wall.zeta", "wall.mu", "wall.e", "wall.n");
    /// Declarations of [`Self::pin`]: `pin.k`, `.zeta`, `.mu`, `.e`, `.n`.
    pub const PIN: ContactNames = ContactNames::of("pin.k", "pin.zeta", "pin.mu", "pin.e", "pin.n");
    /// Declaration of [`Self::pin_count`], 0..=[`MAX_PINS`] (0: the wall alone).
    pub const PIN_COUNT: Param = Param::new("pin.count", "", Bounds::closed(0.0, MAX_PINS as f64));
    /// Declarations of [`Self::pin_angles`], `pin[i].angle`, rad, within one turn either way.
    pub const PIN_ANGLE: Indexed =
        Indexed { stem: "pin", field: ".angle", unit: "rad", bounds: Bounds::closed(-2.0 * PI, 2.0 * PI) };
    /// Declaration of [`Self::v_reg`], m/s (> 0: at 0 the regularised law is 0/0 at rest).
    pub const V_REG: Param = Param::new("v_reg", "m/s", Bounds::POSITIVE);
    /// Declaration of [`Self::drive_gain`], N m s/rad.
    pub const DRIVE_GAIN: Param = Param::new("drive.gain", "N.m.s/rad", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::drive_torque_max`], N m.
    pub const DRIVE_TORQUE_MAX: Param = Param::new("drive.torque_max", "N.m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::drive_torque_ratio`], multiples of T_min (0 outside torque mode,
    /// checked in `validate`).
    pub const DRIVE_TORQUE_RATIO: Param = Param::new("drive.torque_ratio", "1", Bounds::closed(-1e6, 1e6));
    /// Declaration of [`Self::rtol`].
    pub const RTOL: Param = Param::new("rtol", "1", Bounds::closed(1e-13, 1e-2));
    /// Declaration of [`Self::atol`], m on x and y (the other states scale it).
    pub const ATOL: Param = Param::new("atol", "1", Bounds::closed(1e-20, 1e-3));
    /// `x0, y0, theta0, vx0, vy0, omega0`; (x0, y0) also within R_b (checked in `validate`).
    pub const Q0: [Param; 6] = [
        Param::new("x0", "m", Bounds::FINITE),
        Param::new("y0", "m", Bounds::FINITE),
        Param::new("theta0", "rad", Bounds::FINITE),
        Param::new("vx0", "m/s", Bounds::FINITE),
        Param::new("vy0", "m/s", Bounds::FINITE),
        Param::new("omega0", "rad/s", Bounds::FINITE),
    ];

    /// Refuse values the model cannot run with; the error names the FMU variable and the allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        Self::M.check(self.m)?;
        Self::R_D.check(self.r_disc)?;
        Self::R_B.check(self.r_bearing)?;
        check("R_b", self.r_bearing, self.r_bearing > self.r_disc, format!("> R_d = {}", self.r_disc))?;
        Self::EPS.check(self.eps)?;
        check("eps", self.eps, self.eps < self.r_disc, format!("[0, R_d = {})", self.r_disc))?;
        Self::K1.check(self.k1)?;
        Self::C1.check(self.c1)?;
        Self::I.check(self.inertia)?;
        self.wall.validate(&Self::WALL)?;
        Self::PIN_COUNT.check(self.pin_count as f64)?;
        for (i, &a) in self.pin_angles.iter().enumerate() {
            Self::PIN_ANGLE.at(i).check(a)?;
        }
        self.pin.validate(&Self::PIN)?;
        self.hertz.validate()?;
        if self.pin_stiffness == PinStiffness::Hertz && self.contact_law != ContactLaw::Restitution {
            return Err(ParamError {
                name: PinStiffness::NAME.into(),
                value: 1.0,
                allowed: "0 with contact.law 0 (Hertz's K δ^1.5 needs contact.law 1)".into(),
            });
        }
        self.slip.validate()?;
        Self::V_REG.check(self.v_reg)?;
        Self::DRIVE_GAIN.check(self.drive_gain)?;
        Self::DRIVE_TORQUE_MAX.check(self.drive_torque_max)?;
        Self::DRIVE_TORQUE_RATIO.check(self.drive_torque_ratio)?;
        if self.drive_torque_ratio != 0.0 && self.drive_mode != DriveMode::Torque {
            return Err(ParamError {
                name: Self::DRIVE_TORQUE_RATIO.name.to_string(),
                value: self.drive_torque_ratio,
                allowed: "0 outside torque mode (drive.mode 0): the speed modes set their own torque".into(),
            });
        }
        Self::RTOL.check(self.rtol)?;
        Self::ATOL.check(self.atol)?;
        for (p, &v) in Self::Q0.iter().zip(&self.q0) {
            p.check(v)?;
        }
        let r = self.q0[0].hypot(self.q0[1]);
        let allowed = format!("|(x0, y0)| <= R_b = {}", self.r_bearing);
        check("x0", self.q0[0], r <= self.r_bearing, &allowed)?;
        check("y0", self.q0[1], r <= self.r_bearing, &allowed)?;
        Ok(())
    }

    /// L_min for the current pin count (docs/model.md, pin geometry); fewer than 3 pins cannot
    /// keep the disc off the wall (0).
    pub fn pin_minimum(&self) -> f64 {
        if self.pin_count < 3 {
            0.0
        } else {
            crate::geometry::min_protrusion(self.r_disc, self.r_bearing, self.pin_count)
        }
    }

    /// Radial clearance r0 = R_b - R_d.
    pub fn gap(&self) -> f64 {
        self.r_bearing - self.r_disc
    }

    /// Natural frequency of the non-rotating shaft, omega = sqrt(k1/m), rad/s.
    pub fn omega_n(&self) -> f64 {
        (self.k1 / self.m).sqrt()
    }

    /// Markert's minimum run-up torque T_min = 1.3 (eps/R_g)^(4/3) I omega^2 with R_g = sqrt(I/m)
    /// (docs/model.md, derived quantities; 6.757406e-3 N m for Appendix A).
    pub fn t_min(&self) -> f64 {
        let kappa = self.m * self.eps * self.eps / self.inertia;
        1.3 * kappa.powf(2.0 / 3.0) * self.inertia * self.omega_n().powi(2)
    }
}

/// Inputs, held constant during one [`super::Rotor::advance`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RotorInputs {
    /// `drive.torque`, N m (torque mode).
    pub torque: f64,
    /// `drive.speed_set`, rad/s (speed and prescribed modes).
    pub speed_set: f64,
    /// `pin[i].protrusion`, m beyond the wall, in [0, r0]. A pin at exactly 0 is retracted into the
    /// wall and takes no load (the wall carries it).
    pub protrusion: [f64; MAX_PINS],
    /// `load.fx`, `load.fy`: external force on the disc at B, N.
    pub load: [f64; 2],
}

impl RotorInputs {
    /// NaN and out-of-range values are refused with the variable's name.
    pub fn validate(&self, p: &RotorParams) -> Result<(), ParamError> {
        // Fast path (every doStep): all valid. Otherwise the checks below name the culprit.
        let finite = [self.torque, self.speed_set, self.load[0], self.load[1]].iter().all(|v| v.is_finite());
        let (r0, n) = (p.gap(), p.pin_count.min(self.protrusion.len()));
        let pins = self.protrusion[..n].iter().all(|&l| l >= 0.0 && l <= r0)
            && self.protrusion[n..].iter().all(|l| l.is_finite());
        if finite && pins {
            return Ok(());
        }
        check("drive.torque", self.torque, true, "finite")?;
        check("drive.speed_set", self.speed_set, true, "finite")?;
        for (i, &l) in self.protrusion.iter().enumerate() {
            Self::check_protrusion(p, i, l)?;
        }
        check("load.fx", self.load[0], true, "finite")?;
        check("load.fy", self.load[1], true, "finite")?;
        Ok(())
    }

    /// The rule for `pin[i+1].protrusion` (index `i` from 0): a pin in use stands out by [0, r0],
    /// where a length that is r0 up to rounding counts as r0 (`geometry::within_gap`); the others need
    /// only be finite.
    pub fn check_protrusion(p: &RotorParams, i: usize, l: f64) -> Result<(), ParamError> {
        let name = format_args!("pin[{}].protrusion", i + 1);
        if i < p.pin_count {
            let r0 = p.gap();
            check(name, l, l >= 0.0 && within_gap(l, r0, p.r_bearing), format_args!("[0, r0 = {r0}]"))
        } else {
            check(name, l, true, "finite")
        }
    }
}
