//! Equations of motion (docs/model.md, plant): shaft, damper, drive, wall and pin contacts.
//!
//! The integrated state is `y = [x, y, theta, vx, vy, omega, D, W]`: the six mechanical states
//! plus two quadratures, D = work dissipated (damper, contact damping, friction) and W = work put in
//! (drive torque and external load), so that E(t) + D(t) - W(t) = E(0) is checkable.

use super::contact::{ContactMemory, Law, NormalLaw, Slopes};
use super::friction::{single_stick_force, stick_forces, Grip, Mobility, Sticking};
use super::params::{DriveMode, FrictionLaw, RotorInputs, RotorParams};
use crate::backdrive::SlipLaw;
use crate::pins::MAX_PINS;
use serde::{Deserialize, Serialize};

/// Length of the integrated state vector.
pub(crate) const NY: usize = 8;
pub(crate) use super::params::NC;

/// Contact forces at one state, from [`contact_forces`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactSum {
    /// Total contact force on the disc (Fx, Fy), N.
    pub force: [f64; 2],
    /// Moment of the contact forces about the mass centre C, N m.
    pub moment: f64,
    /// Wall normal force N >= 0, N.
    pub wall_normal: f64,
    /// Wall tangential (friction) force f along t = z x n, N.
    pub wall_friction: f64,
    /// Normal force on each pin (as given by the pin's index), N.
    pub pin_normal: [f64; MAX_PINS],
    /// Friction force at each pin along t = z x u, N.
    pub pin_friction: [f64; MAX_PINS],
    /// Rate of dissipation in the contacts (damping + friction), W (>= 0; a sticking contact adds
    /// -f v_t, whose slip is zero only to the integrator's error).
    pub dissipation: f64,
}

/// Geometry of one contact at a disc centre: outward unit normal n (disc centre toward the
/// obstacle), w with d n / d B = w (I - n n^T) (1/r for the wall, -1/d for a pin), the lever
/// from B to the contact point, and the penetration (> 0 in contact).
#[derive(Clone, Copy)]
struct Contact {
    n: [f64; 2],
    w: f64,
    lever: f64,
    delta: f64,
}

/// Everything the right-hand side needs, precomputed from parameters and the held inputs.
#[derive(Clone, Debug)]
pub(crate) struct Plant {
    m: f64,
    inv_m: f64,
    inv_i: f64,
    inertia: f64,
    eps: f64,
    k1: f64,
    c1: f64,
    r_d: f64,
    r0: f64,
    /// The normal-force laws of the wall (0) and the pins (1), before any onset.
    laws: [Law; 2],
    /// Friction coefficients of the wall (0) and the pins (1).
    mu: [f64; 2],
    v_reg2: f64,
    /// The pins' back-drive law, applied at each pin impact's release.
    slip: SlipLaw,
    friction: FrictionLaw,
    /// Active pins: (original index, tip x, tip y).
    npins: usize,
    /// Where pin i is in `pins` ([`NO_SLOT`]: retracted or absent).
    slot: [usize; MAX_PINS],
    pins: [(usize, f64, f64); MAX_PINS],
    drive: Drive,
    load: [f64; 2],
    pub(crate) contacts: bool,
}

#[derive(Clone, Copy, Debug)]
enum Drive {
    Torque(f64),
    Speed { set: f64, gain: f64, tmax: f64 },
    Prescribed,
}

/// Where the right-hand side is evaluated: the state, (sin, cos) of its angle, the contacts (the
/// set, or with `None` those penetrating) and their memory (onset speeds and grips).
#[derive(Clone, Copy)]
struct At<'a> {
    y: &'a [f64; NY],
    s: f64,
    c: f64,
    set: Option<&'a [bool; NC]>,
    mem: &'a ContactMemory,
}

/// [`Plant`]'s slot of a pin that is not in contact's reach (retracted or absent).
const NO_SLOT: usize = usize::MAX;

impl Plant {
    pub(crate) fn new(p: &RotorParams, u: &RotorInputs) -> Plant {
        let pin = p.pin_contact();
        let mut pins = [(0usize, 0.0, 0.0); MAX_PINS];
        let mut slot = [NO_SLOT; MAX_PINS];
        let mut npins = 0;
        for (i, (&angle, &pr)) in p.pin_angles.iter().zip(&u.protrusion).enumerate().take(p.pin_count) {
            // A pin at zero protrusion is flush with the wall: the wall carries the load.
            if pr > 0.0 {
                // A protrusion that is r0 up to rounding (geometry::within_gap) is r0.
                let rho = p.r_bearing - pr.min(p.gap());
                let (s, c) = angle.sin_cos();
                pins[npins] = (i, rho * c, rho * s);
                slot[i] = npins;
                npins += 1;
            }
        }
        let drive = match p.drive_mode {
            DriveMode::Torque => Drive::Torque(u.torque + p.drive_torque_ratio * p.t_min()),
            DriveMode::Speed => {
                Drive::Speed { set: u.speed_set, gain: p.drive_gain, tmax: p.drive_torque_max }
            }
            DriveMode::Prescribed => Drive::Prescribed,
        };
        Plant {
            m: p.m,
            inv_m: 1.0 / p.m,
            inv_i: 1.0 / p.inertia,
            inertia: p.inertia,
            eps: p.eps,
            k1: p.k1,
            c1: p.c1,
            r_d: p.r_disc,
            r0: p.gap(),
            laws: [Law::new(p.contact_law, &p.wall, p.m), Law::new(p.contact_law, &pin, p.m)],
            mu: [p.wall.mu, pin.mu],
            v_reg2: p.v_reg * p.v_reg,
            slip: p.slip,
            friction: p.friction_law,
            npins,
            pins,
            slot,
            drive,
            load: u.load,
            contacts: true,
        }
    }

    /// The law of contact `j`'s kind (wall 0, pin i at 1 + i), before any onset.
    #[inline(always)]
    fn kind_law(&self, j: usize) -> &Law {
        &self.laws[(j > 0) as usize]
    }

    /// The law of contact `j` since its last onset, as `mem` remembers it.
    #[inline(always)]
    fn law_of(&self, j: usize, mem: &ContactMemory) -> Law {
        self.kind_law(j).at_onset(mem.onset_speed[j])
    }

    /// Friction coefficient of contact `j`.
    #[inline(always)]
    fn mu(&self, j: usize) -> f64 {
        self.mu[(j > 0) as usize]
    }

    /// The pins' back-drive law.
    pub(crate) fn slip_law(&self) -> SlipLaw {
        self.slip
    }

    /// The disc's mass, kg.
    pub(crate) fn mass(&self) -> f64 {
        self.m
    }

    /// Coulomb friction with stick (`friction.law = 1`).
    pub(crate) fn coulomb(&self) -> bool {
        self.friction == FrictionLaw::Stick
    }

    /// Whether the sticking contacts' forces are to be solved (friction.law 1 and a grip
    /// [`Grip::Stick`] in `mem`).
    #[inline(always)]
    fn sticks(&self, mem: &ContactMemory) -> bool {
        self.coulomb() && mem.sticking()
    }

    /// Whether contact `j`'s onset sets its force (the restitution law's damping): f(y) is then
    /// to be evaluated again after it.
    pub(crate) fn onset_sets_force(&self, j: usize) -> bool {
        self.kind_law(j).remembers_onset()
    }

    /// Whether a contact's force is a power law delta^n with n != 1 (whose steps are graded).
    pub(crate) fn power_law(&self) -> bool {
        self.laws.iter().any(|l| l.exponent() != 1.0)
    }

    /// The onset cap of contact `j` at approach speed `v` (see [`NormalLaw::onset_cap`]), s.
    #[inline]
    pub(crate) fn onset_cap(&self, j: usize, v: f64) -> f64 {
        self.kind_law(j).onset_cap(self.m, v)
    }

    /// Elastic force of contact `j` at penetration `delta` > 0 (k delta, or K delta^n), N.
    pub(crate) fn spring_force(&self, j: usize, delta: f64) -> f64 {
        self.kind_law(j).normal(delta, 0.0).0
    }

    /// Penetrations (> 0 in contact) of the wall (index 0) and the pins (1 + original index);
    /// unused entries are -inf. Depends on x, y only.
    #[inline]
    pub(crate) fn penetrations(&self, x: f64, y: f64, g: &mut [f64; NC]) {
        *g = [f64::NEG_INFINITY; NC];
        if !self.contacts {
            return;
        }
        g[0] = (x * x + y * y).sqrt() - self.r0;
        for &(i, tx, ty) in &self.pins[..self.npins] {
            let (dx, dy) = (tx - x, ty - y);
            g[1 + i] = self.r_d - (dx * dx + dy * dy).sqrt();
        }
    }

    /// Forces of contact `j` with geometry `geo` (penetration rate from `q`, law and grip as
    /// `mem` remembers them). Returns (N, f): the normal force magnitude and the tangential force
    /// along t = z x n. Adds force, moment about B and dissipation to the accumulators.
    #[inline(always)]
    fn contact_force(
        &self,
        (j, geo): (usize, &Contact),
        q: &[f64],
        ext: bool,
        mem: &ContactMemory,
        acc: &mut [f64; 4],
    ) -> (f64, f64) {
        let Contact { n, lever, delta, .. } = *geo;
        let (law, mu, grip) = (self.law_of(j, mem), self.mu(j), mem.grip[j]);
        let (vx, vy, om) = (q[3], q[4], q[5]);
        let ddot = n[0] * vx + n[1] * vy;
        let (fe, mut nf) = law.normal(delta, ddot);
        // A contact of the located set evaluated past its release (`ext`, only in an integrator
        // trial that is then redone to end on the release): a law continues into tension where
        // it can (`NormalLaw::past_release`), so the trial's field stays smooth and its error
        // test does not fail on the kink of the clip. Never in an accepted step (there
        // delta >= 0 up to the location).
        if ext && delta < 0.0 {
            if let Some(continued) = law.past_release(delta, ddot) {
                nf = continued;
            }
        }
        // t = z x n = (-n_y, n_x); slip of the disc material at the contact point.
        let vt = -n[1] * vx + n[0] * vy + om * lever;
        let f = match self.friction {
            FrictionLaw::Regularised => -mu * nf * vt / (vt * vt + self.v_reg2).sqrt(),
            // A sticking contact's force is solved once all the others are known (`add_stick`).
            FrictionLaw::Stick => -mu * nf * grip.slip_factor(vt),
        };
        acc[0] += -nf * n[0] - f * n[1];
        acc[1] += -nf * n[1] + f * n[0];
        acc[2] += lever * f;
        // Power balance (docs/model.md, energy): -(k delta - N) delta_dot - f v_t (k delta^n for law 1).
        acc[3] += -(fe - nf) * ddot - f * vt;
        (nf, f)
    }

    /// Calls `f` for each contact to evaluate at the disc centre (x, y): those penetrating, or
    /// with `set`, those in the set (the Jacobian's side of an onset). `f` gets the contact's
    /// index (wall 0, pin i at 1 + i) and its [`Contact`] geometry.
    #[inline(always)]
    fn each_contact(&self, x: f64, y: f64, set: Option<&[bool; NC]>, mut f: impl FnMut(usize, Contact)) {
        if !self.contacts {
            return;
        }
        let r2 = x * x + y * y;
        if set.map_or(r2 > self.r0 * self.r0, |a| a[0] && r2 > 0.0) {
            f(0, self.wall_contact(x, y, r2));
        }
        let rd2 = self.r_d * self.r_d;
        for &(i, tx, ty) in &self.pins[..self.npins] {
            if set.is_some_and(|a| !a[1 + i]) {
                continue;
            }
            let (dx, dy) = (tx - x, ty - y);
            let d2 = dx * dx + dy * dy;
            if set.map_or(d2 < rd2, |_| d2 > 0.0) {
                f(1 + i, self.pin_contact(dx, dy, d2));
            }
        }
    }

    #[inline(always)]
    fn wall_contact(&self, x: f64, y: f64, r2: f64) -> Contact {
        let r = r2.sqrt();
        let delta = r - self.r0;
        Contact { n: [x / r, y / r], w: 1.0 / r, lever: self.r_d - delta, delta }
    }

    /// Pin contact from the vector (dx, dy) from the disc centre to the tip, d2 = its length^2.
    #[inline(always)]
    fn pin_contact(&self, dx: f64, dy: f64, d2: f64) -> Contact {
        let d = d2.sqrt();
        Contact { n: [dx / d, dy / d], w: -1.0 / d, lever: d, delta: self.r_d - d }
    }

    /// Geometry of contact `j` at the disc centre (x, y), touching or not (None for an absent or
    /// retracted pin, or a degenerate direction).
    fn contact_at(&self, j: usize, x: f64, y: f64) -> Option<Contact> {
        if j == 0 {
            let r2 = x * x + y * y;
            (r2 > 0.0).then(|| self.wall_contact(x, y, r2))
        } else {
            let &(_, tx, ty) = self.pins.get(*self.slot.get(j - 1)?)?;
            let (dx, dy) = (tx - x, ty - y);
            let d2 = dx * dx + dy * dy;
            (d2 > 0.0).then(|| self.pin_contact(dx, dy, d2))
        }
    }

    /// Whether contact `j` is absent or its gap at the disc centre (x, y) is at least `margin`,
    /// from squared distances (no square root: the no-tunnel bound's test for far contacts).
    #[inline]
    pub(crate) fn clear_by(&self, j: usize, x: f64, y: f64, margin: f64) -> bool {
        if j == 0 {
            let r = self.r0 - margin;
            r > 0.0 && x * x + y * y <= r * r
        } else {
            match self.slot.get(j - 1).and_then(|&k| self.pins.get(k)) {
                Some(&(_, tx, ty)) => {
                    let (dx, dy, d) = (tx - x, ty - y, self.r_d + margin);
                    dx * dx + dy * dy >= d * d
                }
                None => true,
            }
        }
    }

    /// Penetration rate n . v_B of contact `j` at state `q` (its approach speed at an onset), m/s.
    pub(crate) fn penetration_rate(&self, j: usize, q: &[f64]) -> f64 {
        self.penetration_and_rate(j, q).1
    }

    /// Penetration of contact `j` at state `q` (m, negative when apart) and its rate (m/s).
    pub(crate) fn penetration_and_rate(&self, j: usize, q: &[f64]) -> (f64, f64) {
        self.contact_at(j, q[0], q[1])
            .map_or((f64::NEG_INFINITY, 0.0), |c| (c.delta, c.n[0] * q[3] + c.n[1] * q[4]))
    }

    /// Open gap of contact `j` at state `q` (m, = -penetration), its rate of closing n . v_B
    /// (m/s) and the curvature factor w of its normal (1/r wall, -1/d pin); None for an absent
    /// or retracted pin, a degenerate direction, or with contacts off.
    #[inline]
    pub(crate) fn gap_rate(&self, j: usize, q: &[f64]) -> Option<(f64, f64, f64)> {
        if !self.contacts {
            return None;
        }
        self.contact_at(j, q[0], q[1]).map(|c| (-c.delta, c.n[0] * q[3] + c.n[1] * q[4], c.w))
    }

    /// Rate of the slip's own dynamics at contact `j` and state `q`, 1/s: d(dv_t/dt)/dv_t of the
    /// regularised friction, mu N v_reg^2 / (v_t^2 + v_reg^2)^(3/2) (1/m + lever^2 / I) (the
    /// friction accelerates the disc along t and spins it about B). Large only for a slip near
    /// v_reg: there an explicit step is unstable unless h is below ~3 / rate.
    pub(crate) fn slip_rate(&self, j: usize, q: &[f64], mem: &ContactMemory) -> f64 {
        if self.coulomb() {
            // No regularisation: the slip has no dynamics of its own.
            return 0.0;
        }
        let Some(c) = self.contact_at(j, q[0], q[1]) else { return 0.0 };
        let ddot = c.n[0] * q[3] + c.n[1] * q[4];
        let nf = self.law_of(j, mem).normal(c.delta.max(0.0), ddot).1;
        let vt = -c.n[1] * q[3] + c.n[0] * q[4] + q[5] * c.lever;
        let root2 = vt * vt + self.v_reg2;
        self.mu(j) * nf * self.v_reg2 / (root2 * root2.sqrt()) * (self.inv_m + c.lever * c.lever * self.inv_i)
    }

    /// Force exponent n of contact `j` (1 for the linear law).
    pub(crate) fn exponent(&self, j: usize) -> f64 {
        self.kind_law(j).exponent()
    }

    /// Normal force of contact `j` at state `q` (0 when it does not penetrate), N, the same law
    /// the right-hand side evaluates, and its rate of change given dq/dt = `dq`, N/s.
    pub(crate) fn normal_force_and_rate(
        &self,
        j: usize,
        q: &[f64],
        dq: &[f64],
        mem: &ContactMemory,
    ) -> (f64, f64) {
        let c = match self.contact_at(j, q[0], q[1]) {
            Some(c) if self.contacts && c.delta > 0.0 => c,
            _ => return (0.0, 0.0),
        };
        let law = self.law_of(j, mem);
        let (v, a) = ([q[3], q[4]], [dq[3], dq[4]]);
        let ddot = c.n[0] * v[0] + c.n[1] * v[1];
        let (fe, nf) = law.normal(c.delta, ddot);
        if nf <= 0.0 {
            return (0.0, 0.0);
        }
        // delta'' = n . a + (d n / dt) . v, d n / dt = w (I - n n^T) v.
        let ddot2 = c.n[0] * a[0] + c.n[1] * a[1] + c.w * (v[0] * v[0] + v[1] * v[1] - ddot * ddot);
        (nf, law.rate(c.delta, ddot, ddot2, fe))
    }

    /// Sum of all contact forces at state `q`; `detail` receives per-contact values if given.
    #[inline(always)]
    fn contacts(
        &self,
        q: &[f64],
        set: Option<&[bool; NC]>,
        mem: &ContactMemory,
        mut detail: Option<&mut ContactSum>,
    ) -> [f64; 4] {
        let mut acc = [0.0; 4];
        let ext = set.is_some();
        self.each_contact(q[0], q[1], set, |j, c| {
            let (nf, f) = self.contact_force((j, &c), q, ext, mem, &mut acc);
            if let Some(d) = detail.as_deref_mut() {
                if j == 0 {
                    d.wall_normal = nf;
                    d.wall_friction = f;
                } else {
                    d.pin_normal[j - 1] = nf;
                    d.pin_friction[j - 1] = f;
                }
            }
        });
        acc
    }

    /// Moment of a force applied at B about C: (B - C) x F = -eps e(theta) x F.
    #[inline(always)]
    fn lever_c(&self, s: f64, c: f64, fx: f64, fy: f64) -> f64 {
        -self.eps * (c * fy - s * fx)
    }

    /// Drive torque at state `q` given the moment `tau` of everything else about C.
    #[inline(always)]
    fn torque(&self, omega: f64, tau: f64) -> f64 {
        match self.drive {
            Drive::Torque(t) => t,
            Drive::Speed { set, gain, tmax } => (gain * (set - omega)).clamp(-tmax, tmax),
            Drive::Prescribed => -tau,
        }
    }

    /// Right-hand side dy/dt of the 8-state system. Allocation-free.
    #[inline]
    pub(crate) fn rhs(&self, y: &[f64; NY], mem: &ContactMemory, dy: &mut [f64; NY]) {
        let (s, c) = y[2].sin_cos();
        self.rhs_sc(y, s, c, None, mem, dy);
    }

    /// [`Plant::rhs`] given (sin, cos) of theta = y[2] (the integrator rotates them from the
    /// step's start instead of calling `sin_cos` at every stage). With `set`, the contacts are
    /// those of the set instead of those penetrating at `y` (see [`Plant::jacobian`]): the
    /// integrator's trial steps integrate the smooth field of the located contact set, and a step
    /// that crosses a switch is redone to end on it, so on every accepted step the two agree.
    #[inline]
    pub(crate) fn rhs_sc(
        &self,
        y: &[f64; NY],
        s: f64,
        c: f64,
        set: Option<&[bool; NC]>,
        mem: &ContactMemory,
        dy: &mut [f64; NY],
    ) {
        let at = At { y, s, c, set, mem };
        self.rhs_slipping(at, dy);
        if self.sticks(mem) {
            self.add_stick(at, dy, |_, _| {});
        }
    }

    /// [`Plant::rhs_sc`] with the memory of `at`, less the forces of the sticking contacts.
    #[inline(always)]
    fn rhs_slipping(&self, at: At, dy: &mut [f64; NY]) {
        let At { y, s, c, set, mem } = at;
        let (x, yy, vx, vy, om) = (y[0], y[1], y[3], y[4], y[5]);
        let con = self.contacts(y, set, mem, None);
        let fx = -self.k1 * x - self.c1 * vx + self.load[0] + con[0];
        let fy = -self.k1 * yy - self.c1 * vy + self.load[1] + con[1];
        let tau = self.lever_c(s, c, fx, fy) + con[2];
        let t_a = self.torque(om, tau);
        let thdd = match self.drive {
            Drive::Prescribed => 0.0,
            _ => (t_a + tau) * self.inv_i,
        };
        let om2 = om * om;
        dy[0] = vx;
        dy[1] = vy;
        dy[2] = om;
        dy[3] = fx * self.inv_m + self.eps * (om2 * c + thdd * s);
        dy[4] = fy * self.inv_m + self.eps * (om2 * s - thdd * c);
        dy[5] = thdd;
        dy[6] = self.c1 * (vx * vx + vy * vy) + con[3];
        dy[7] = t_a * om + self.load[0] * vx + self.load[1] * vy;
    }

    /// Sticking contact `j` with geometry `g` at `y`, its slip rate from `dy` (the rates without
    /// its friction): v_t = t . v + omega lever, so dv_t/dt = t . a + (dt/dt) . v + lever
    /// theta'' - omega d delta/dt, with dn/dt = w (I - n n^T) v, t = z x n and d lever/dt =
    /// -d delta/dt for both kinds.
    #[inline(always)]
    fn sticking(j: usize, g: &Contact, y: &[f64; NY], dy: &[f64; NY]) -> Sticking {
        let (vx, vy, om) = (y[3], y[4], y[5]);
        let t = [-g.n[1], g.n[0]];
        let ddot = g.n[0] * vx + g.n[1] * vy;
        let dn = [g.w * (vx - ddot * g.n[0]), g.w * (vy - ddot * g.n[1])];
        let rate0 = t[0] * dy[3] + t[1] * dy[4] - dn[1] * vx + dn[0] * vy + g.lever * dy[5] - om * ddot;
        Sticking { j, t, lever: g.lever, vt: t[0] * vx + t[1] * vy + om * g.lever, rate0 }
    }

    fn mobility(&self, s: f64, c: f64) -> Mobility {
        let inv_i = if let Drive::Prescribed = self.drive { 0.0 } else { self.inv_i };
        Mobility { inv_m: self.inv_m, inv_i, eps: self.eps, s, c }
    }

    /// Adds the forces of the sticking contacts (grip [`Grip::Stick`], among those evaluated at
    /// `y`: the set, or those penetrating) to `dy`, the rates of [`Plant::rhs_slipping`]; `each`
    /// gets every sticking contact with its force. One contact sticks at a time in practice: it
    /// takes a scalar solve, more take [`stick_forces`].
    #[inline]
    fn add_stick(&self, at: At, dy: &mut [f64; NY], mut each: impl FnMut(&Sticking, f64)) {
        let At { y, s, c, set, mem } = at;
        let mob = self.mobility(s, c);
        let mut st = [None; NC];
        let mut n = 0;
        self.each_contact(y[0], y[1], set, |j, g| {
            if mem.grip[j] == Grip::Stick {
                st[n] = Some(Self::sticking(j, &g, y, dy));
                n += 1;
            }
        });
        let mut f = [0.0; NC];
        if n == 1 {
            f[0] = single_stick_force(st[0].as_ref().expect("one"), &mob);
        } else if n > 1 {
            let list: [Sticking; NC] = std::array::from_fn(|k| st[k].unwrap_or_default());
            f = stick_forces(&list[..n], &mob);
        }
        for (sk, &fk) in st[..n].iter().flatten().zip(&f) {
            let [ax, ay, th] = mob.response(sk.t, sk.lever);
            dy[3] += fk * ax;
            dy[4] += fk * ay;
            dy[5] += fk * th;
            dy[6] -= fk * sk.vt;
            if let Drive::Prescribed = self.drive {
                // The drive holds the spin: its torque takes the friction's moment about C.
                dy[7] -= fk * mob.moment(sk.t, sk.lever) * y[5];
            }
            each(sk, fk);
        }
    }

    /// Friction force contact `j` would need to stick at `y` (the located set, the other grips
    /// as they are), N along t.
    pub(crate) fn stick_force_needed(
        &self,
        j: usize,
        y: &[f64; NY],
        (s, c): (f64, f64),
        set: &[bool; NC],
        mem: &ContactMemory,
    ) -> f64 {
        let mut mem = *mem;
        mem.grip[j] = Grip::Stick;
        self.stick_force(j, At { y, s, c, set: Some(set), mem: &mem })
    }

    /// The force of sticking contact `j` at `at` (0 if it is not evaluated there).
    fn stick_force(&self, j: usize, at: At) -> f64 {
        let mut dy = [0.0; NY];
        self.rhs_slipping(at, &mut dy);
        let mut fj = 0.0;
        self.add_stick(at, &mut dy, |sk, f| {
            if sk.j == j {
                fj = f;
            }
        });
        fj
    }

    /// The switching function of contact `j`'s grip at `y` (friction.law 1; positive while the
    /// grip holds): the slip along its direction while slipping, the margin mu N - |f| of the
    /// force while sticking.
    pub(crate) fn grip_margin(
        &self,
        j: usize,
        y: &[f64; NY],
        (s, c): (f64, f64),
        set: &[bool; NC],
        mem: &ContactMemory,
    ) -> f64 {
        let Some(g) = self.contact_at(j, y[0], y[1]) else { return 1.0 };
        let vt = -g.n[1] * y[3] + g.n[0] * y[4] + y[5] * g.lever;
        match mem.grip[j] {
            Grip::Forward => vt,
            Grip::Backward => -vt,
            Grip::Sign => 1.0,
            Grip::Stick => {
                let f = self.stick_force(j, At { y, s, c, set: Some(set), mem });
                self.friction_limit(j, y, mem) - f.abs()
            }
        }
    }

    /// mu N of contact `j` at `y`: the largest friction force it can take, N.
    pub(crate) fn friction_limit(&self, j: usize, y: &[f64], mem: &ContactMemory) -> f64 {
        let Some(g) = self.contact_at(j, y[0], y[1]) else { return 0.0 };
        let ddot = g.n[0] * y[3] + g.n[1] * y[4];
        self.mu(j) * self.law_of(j, mem).normal(g.delta, ddot).1
    }

    /// Slip v_t of contact `j` at `y` (0 without its geometry).
    pub(crate) fn slip(&self, j: usize, y: &[f64]) -> f64 {
        self.contact_at(j, y[0], y[1]).map_or(0.0, |g| -g.n[1] * y[3] + g.n[0] * y[4] + y[5] * g.lever)
    }

    /// Jacobian-vector pieces of one contact (see [`Plant::contact_force`]): adds the gradients (with
    /// respect to `q = (x, y, theta, vx, vy, omega)`) of Fx, Fy, the moment about B and the
    /// dissipation rate to `dacc`. For both kinds of contact the penetration has gradient n and
    /// the lever -n in (x, y); d n / d B = w (I - n n^T).
    #[inline(always)]
    fn law_jac(&self, (j, geo): (usize, &Contact), q: &[f64], mem: &ContactMemory, dacc: &mut [[f64; 6]; 4]) {
        let Contact { n, w, lever, delta } = *geo;
        let (law, mu) = (self.law_of(j, mem), self.mu(j));
        let (vx, vy, om) = (q[3], q[4], q[5]);
        // Gradients of n_x, n_y, delta and the lever.
        let mut dnx = [0.0; 6];
        let mut dny = [0.0; 6];
        dnx[0] = w * (1.0 - n[0] * n[0]);
        dnx[1] = -w * n[0] * n[1];
        dny[0] = dnx[1];
        dny[1] = w * (1.0 - n[1] * n[1]);
        let mut ddel = [0.0; 6];
        ddel[0] = n[0];
        ddel[1] = n[1];
        let ddot = n[0] * vx + n[1] * vy;
        // Elastic force fe and its slope ke; raw normal force nraw, d nraw = a d delta + b d ddot.
        let Slopes { fe, ke, nraw, a, b } = law.slopes(delta, ddot);
        let nf = nraw.max(0.0);
        let vt = -n[1] * vx + n[0] * vy + om * lever;
        let root2 = vt * vt + self.v_reg2;
        let root = root2.sqrt();
        let sg = vt / root;
        let dsg = self.v_reg2 / (root2 * root);
        let f = -mu * nf * sg;
        let mut dd = [0.0; 6];
        let mut dvt = [0.0; 6];
        let mut dnf = [0.0; 6];
        let mut df = [0.0; 6];
        for i in 0..6 {
            dd[i] = dnx[i] * vx + dny[i] * vy;
            // d lever = -d delta.
            dvt[i] = -dny[i] * vx + dnx[i] * vy - om * ddel[i];
        }
        dd[3] += n[0];
        dd[4] += n[1];
        dvt[3] -= n[1];
        dvt[4] += n[0];
        dvt[5] += lever;
        // At an onset the contact is in the set with delta ~ 0 (either sign by rounding): take
        // the in-contact side, as the step that follows is.
        let loaded = nraw > 0.0 || delta <= 0.0;
        for i in 0..6 {
            if loaded {
                dnf[i] = a * ddel[i] + b * dd[i];
            }
            df[i] = -mu * (dnf[i] * sg + nf * dsg * dvt[i]);
            dacc[0][i] += -dnf[i] * n[0] - nf * dnx[i] - df[i] * n[1] - f * dny[i];
            dacc[1][i] += -dnf[i] * n[1] - nf * dny[i] + df[i] * n[0] + f * dnx[i];
            dacc[2][i] += -ddel[i] * f + lever * df[i];
            dacc[3][i] += -(ke * ddel[i] - dnf[i]) * ddot - (fe - nf) * dd[i] - df[i] * vt - f * dvt[i];
        }
    }

    /// Analytic Jacobian d(dy)/d(q) of [`Plant::rhs`] with respect to the six mechanical states
    /// (all eight rows; the quadratures do not feed back). Exact except at the kinks of the
    /// normal-force clip and the drive-torque clamp, where it takes the one-sided value.
    ///
    /// The contacts are those of `active` (the integrator's located contact set), not of the
    /// geometry at `y`: a step starts exactly on an onset or a release, where the penetration is
    /// zero to rounding, and a Rosenbrock step needs the Jacobian of the side it integrates on
    /// (with the stiffness of a just-touched wall missing, its order and error estimate fail).
    #[cfg(test)]
    pub(crate) fn jacobian(&self, y: &[f64; NY], active: &[bool; NC], mem: &ContactMemory) -> [[f64; 6]; NY] {
        let (s, c) = y[2].sin_cos();
        self.jacobian_sc(y, s, c, active, mem)
    }

    /// [`Plant::jacobian`] given (sin, cos) of theta = y[2].
    pub(crate) fn jacobian_sc(
        &self,
        y: &[f64; NY],
        s: f64,
        c: f64,
        active: &[bool; NC],
        mem: &ContactMemory,
    ) -> [[f64; 6]; NY] {
        let (x, yy, vx, vy, om) = (y[0], y[1], y[3], y[4], y[5]);
        let con = self.contacts(y, Some(active), mem, None);
        let mut dcon = [[0.0; 6]; 4];
        self.each_contact(x, yy, Some(active), |j, c| self.law_jac((j, &c), y, mem, &mut dcon));
        let fx = -self.k1 * x - self.c1 * vx + self.load[0] + con[0];
        let fy = -self.k1 * yy - self.c1 * vy + self.load[1] + con[1];
        let mut dfx = dcon[0];
        let mut dfy = dcon[1];
        dfx[0] -= self.k1;
        dfx[3] -= self.c1;
        dfy[1] -= self.k1;
        dfy[4] -= self.c1;
        let tau = self.lever_c(s, c, fx, fy) + con[2];
        let mut dtau = [0.0; 6];
        for i in 0..6 {
            dtau[i] = -self.eps * (c * dfy[i] - s * dfx[i]) + dcon[2][i];
        }
        dtau[2] += self.eps * (s * fy + c * fx);
        let t_a = self.torque(om, tau);
        let mut dta = [0.0; 6];
        match self.drive {
            Drive::Torque(_) => {}
            Drive::Speed { set, gain, tmax } => {
                if (gain * (set - om)).abs() < tmax {
                    dta[5] = -gain;
                }
            }
            Drive::Prescribed => {
                for i in 0..6 {
                    dta[i] = -dtau[i];
                }
            }
        }
        let (thdd, dthdd) = match self.drive {
            Drive::Prescribed => (0.0, [0.0; 6]),
            _ => ((t_a + tau) * self.inv_i, std::array::from_fn(|i| (dta[i] + dtau[i]) * self.inv_i)),
        };
        let om2 = om * om;
        let mut j = [[0.0; 6]; NY];
        j[0][3] = 1.0;
        j[1][4] = 1.0;
        j[2][5] = 1.0;
        for i in 0..6 {
            j[3][i] = dfx[i] * self.inv_m + self.eps * dthdd[i] * s;
            j[4][i] = dfy[i] * self.inv_m - self.eps * dthdd[i] * c;
            j[5][i] = dthdd[i];
            j[6][i] = dcon[3][i];
            j[7][i] = dta[i] * om;
        }
        j[3][2] += self.eps * (-om2 * s + thdd * c);
        j[3][5] += self.eps * 2.0 * om * c;
        j[4][2] += self.eps * (om2 * c + thdd * s);
        j[4][5] += self.eps * 2.0 * om * s;
        j[6][3] += 2.0 * self.c1 * vx;
        j[6][4] += 2.0 * self.c1 * vy;
        j[7][3] += self.load[0];
        j[7][4] += self.load[1];
        j[7][5] += t_a;
        j
    }

    /// Contact forces with per-contact detail.
    pub(crate) fn contact_sum(&self, q: &[f64], mem: &ContactMemory) -> ContactSum {
        self.contact_sum_sc(q, q[2].sin_cos(), mem)
    }

    /// [`Plant::contact_sum`] given (sin, cos) of q[2] (the `_sc` variants let the outputs take
    /// one `sin_cos`).
    pub(crate) fn contact_sum_sc(&self, q: &[f64], (s, c): (f64, f64), mem: &ContactMemory) -> ContactSum {
        let mut d = ContactSum::default();
        let mut acc = self.contacts(q, None, mem, Some(&mut d));
        if self.sticks(mem) {
            let y = full6(q);
            let mut dy = [0.0; NY];
            let at = At { y: &y, s, c, set: None, mem };
            self.rhs_slipping(at, &mut dy);
            self.add_stick(at, &mut dy, |sk, f| {
                acc[0] += f * sk.t[0];
                acc[1] += f * sk.t[1];
                acc[2] += f * sk.lever;
                acc[3] -= f * sk.vt;
                if sk.j == 0 {
                    d.wall_friction = f;
                } else {
                    d.pin_friction[sk.j - 1] = f;
                }
            });
        }
        d.force = [acc[0], acc[1]];
        d.moment = acc[2] + self.lever_c(s, c, acc[0], acc[1]);
        d.dissipation = acc[3];
        d
    }

    /// Drive torque that acts at state `q`, given the contacts already summed there: the lever
    /// about C is linear in the force, so only the shaft, damper and load part is added.
    pub(crate) fn drive_torque_sc(&self, q: &[f64], contacts: &ContactSum, (s, c): (f64, f64)) -> f64 {
        let fx = -self.k1 * q[0] - self.c1 * q[3] + self.load[0];
        let fy = -self.k1 * q[1] - self.c1 * q[4] + self.load[1];
        let tau = self.lever_c(s, c, fx, fy) + contacts.moment;
        self.torque(q[5], tau)
    }

    /// E (docs/model.md, energy): kinetic + shaft + contact spring energy.
    pub(crate) fn energy(&self, q: &[f64]) -> f64 {
        self.energy_sc(q, q[2].sin_cos())
    }

    pub(crate) fn energy_sc(&self, q: &[f64], (s, c): (f64, f64)) -> f64 {
        let vcx = q[3] - self.eps * q[5] * s;
        let vcy = q[4] + self.eps * q[5] * c;
        let mut e = 0.5 * self.m * (vcx * vcx + vcy * vcy)
            + 0.5 * self.inertia * q[5] * q[5]
            + 0.5 * self.k1 * (q[0] * q[0] + q[1] * q[1]);
        // The contacts the force law selects (a penetration's sqrt only for those).
        self.each_contact(q[0], q[1], None, |j, c| {
            if c.delta > 0.0 {
                e += self.kind_law(j).energy(c.delta);
            }
        });
        e
    }

    /// Angular momentum about the bearing centre O: m (r_C x v_C) + I omega.
    pub(crate) fn angular_momentum(&self, q: &[f64]) -> f64 {
        self.angular_momentum_sc(q, q[2].sin_cos())
    }

    pub(crate) fn angular_momentum_sc(&self, q: &[f64], (s, c): (f64, f64)) -> f64 {
        let (rx, ry) = (q[0] + self.eps * c, q[1] + self.eps * s);
        let vcx = q[3] - self.eps * q[5] * s;
        let vcy = q[4] + self.eps * q[5] * c;
        self.m * (rx * vcy - ry * vcx) + self.inertia * q[5]
    }
}

fn full(q: &[f64; 6]) -> [f64; NY] {
    [q[0], q[1], q[2], q[3], q[4], q[5], 0.0, 0.0]
}

/// The state `q` (six or eight entries) as the eight-state vector.
fn full6(q: &[f64]) -> [f64; NY] {
    std::array::from_fn(|i| if i < 6 { q[i] } else { 0.0 })
}

/// Contact forces at state `q = (x, y, theta, vx, vy, omega)` with the given pin protrusions
/// (static evaluation of the contact routine used by the integrator; oracle O4). With the
/// restitution law no onset is known here, so its damping D is 0.
pub fn contact_forces(p: &RotorParams, q: &[f64; 6], protrusion: &[f64; MAX_PINS]) -> ContactSum {
    let u = RotorInputs { protrusion: *protrusion, ..Default::default() };
    Plant::new(p, &u).contact_sum(&full(q), &ContactMemory::UNLOCATED)
}

/// Penetrations of the wall (index 0) and pins (1 + i; -inf for absent or retracted pins), m:
/// the switching functions the integrator locates, positive in contact.
pub fn penetrations(p: &RotorParams, x: f64, y: f64, protrusion: &[f64; MAX_PINS]) -> [f64; NC] {
    let u = RotorInputs { protrusion: *protrusion, ..Default::default() };
    let mut g = [0.0; NC];
    Plant::new(p, &u).penetrations(x, y, &mut g);
    g
}

/// dq/dt of the mechanical state (the same function the integrator uses).
pub fn rhs(p: &RotorParams, inputs: &RotorInputs, q: &[f64; 6]) -> [f64; 6] {
    let mut dy = [0.0; NY];
    Plant::new(p, inputs).rhs(&full(q), &ContactMemory::UNLOCATED, &mut dy);
    [dy[0], dy[1], dy[2], dy[3], dy[4], dy[5]]
}

/// E (docs/model.md, energy) at state `q` (kinetic, shaft and contact spring energy), J.
pub fn energy(p: &RotorParams, q: &[f64; 6], protrusion: &[f64; MAX_PINS]) -> f64 {
    let u = RotorInputs { protrusion: *protrusion, ..Default::default() };
    Plant::new(p, &u).energy(q)
}

/// Angular momentum about the bearing centre, L_O = m (r_C x v_C) + I omega, kg m^2/s.
pub fn angular_momentum(p: &RotorParams, q: &[f64; 6]) -> f64 {
    Plant::new(p, &RotorInputs::default()).angular_momentum(q)
}

/// Whirl rate of the disc centre (x vy - y vx)/r^2, rad/s (0 at the origin).
pub fn whirl_rate(q: &[f64; 6]) -> f64 {
    let r2 = q[0] * q[0] + q[1] * q[1];
    if r2 > 0.0 {
        (q[0] * q[4] - q[1] * q[3]) / r2
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotor::params::ContactLaw;

    type Y = [f64; NY];
    type Mat = [[f64; 6]; NY];

    /// Typical size of each mechanical state (m, rad, m/s, rad/s): difference steps and the
    /// scale of the comparison.
    const TYP: [f64; 6] = [1e-3, 1e-3, 1.0, 1e-2, 1e-2, 1.0];

    /// Central-difference Jacobian, for checking the analytic one.
    fn fd_jacobian(plant: &Plant, y: &Y, mem: &ContactMemory) -> Mat {
        let mut j: Mat = [[0.0; 6]; NY];
        for c in 0..6 {
            let d = 1e-7 * y[c].abs().max(TYP[c]);
            let (mut yp, mut ym) = (*y, *y);
            yp[c] += d;
            ym[c] -= d;
            let (mut fp, mut fm) = ([0.0; NY], [0.0; NY]);
            plant.rhs(&yp, mem, &mut fp);
            plant.rhs(&ym, mem, &mut fm);
            for r in 0..NY {
                j[r][c] = (fp[r] - fm[r]) / (yp[c] - ym[c]);
            }
        }
        j
    }

    /// The analytic Jacobian (of the RODAS5 steps) against central differences: free flight, wall
    /// contact sliding and rolling (slip of order v_reg), one pin, two pins at the 45 degree
    /// corner; torque, speed and prescribed drive; with and without contact damping.
    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        use std::f64::consts::PI;
        let base = RotorParams { c1: 0.3, ..Default::default() };
        let r0 = base.gap();
        let l = 1.1 * crate::geometry::min_protrusion(base.r_disc, base.r_bearing, 4);
        let rho = base.r_bearing - l;
        let nopin = RotorParams { pin_count: 0, ..base.clone() };
        let mut damped = nopin.clone();
        damped.wall.zeta = 0.05;
        let u = RotorInputs { torque: 0.7, load: [3.0, -2.0], ..Default::default() };
        let mut pins = u;
        pins.protrusion[..4].fill(l);
        let mut cases: Vec<(&str, RotorParams, RotorInputs, Y)> = Vec::new();
        cases.push(("free", nopin.clone(), u, [1e-3, -2e-3, 0.3, 0.05, -0.02, 40.0, 0.0, 0.0]));
        // Wall contact 20 um deep, sliding (|v_t| >> v_reg).
        let (pen, (sa, ca)) = (20e-6, 0.7_f64.sin_cos());
        let rw = r0 + pen;
        let wall = [rw * ca, rw * sa, 1.1, -0.3 * sa + 0.01 * ca, 0.3 * ca + 0.01 * sa, 30.0, 0.0, 0.0];
        cases.push(("wall slip", nopin.clone(), u, wall));
        cases.push(("wall slip damped", damped.clone(), u, wall));
        // Rolling: slip t.v + omega l = 4e-4 m/s, inside the regularisation.
        let om = 60.0;
        let vtb = -om * (base.r_disc - pen) + 4e-4;
        let roll = [rw * ca, rw * sa, 2.0, -vtb * sa + 0.02 * ca, vtb * ca + 0.02 * sa, om, 0.0, 0.0];
        cases.push(("rolling", nopin.clone(), u, roll));
        cases.push(("rolling damped", damped.clone(), u, roll));
        let speed = RotorParams { drive_mode: DriveMode::Speed, ..nopin.clone() };
        let us = RotorInputs { speed_set: 65.0, ..u };
        cases.push(("rolling speed drive", speed, us, roll));
        let presc = RotorParams { drive_mode: DriveMode::Prescribed, ..nopin.clone() };
        cases.push(("rolling prescribed", presc, us, roll));
        // Pin 0 (angle 0), 2 um deep; then the 45 degree corner on pins 0 and 1.
        let xp = rho - base.r_disc + 2e-6;
        let pin = [xp, 1e-4, 0.4, 0.03, 0.2, 25.0, 0.0, 0.0];
        cases.push(("pin", base.clone(), pins, pin));
        let mut dpin = base.clone();
        dpin.pin.zeta = 0.02;
        cases.push(("pin damped", dpin, pins, pin));
        let rc = 4.7595e-3; // r_free at 45 degrees is 4.75849 mm (docs/model.md, pin geometry)
        let corner = [rc * (PI / 4.0).cos(), rc * (PI / 4.0).sin(), 5.0, 0.02, 0.01, -12.0, 0.0, 0.0];
        cases.push(("two pins", base.clone(), pins, corner));
        // Restitution law: Hertz wall sliding, rolling and damped, a Hertz pin, a linear-exponent
        // pin at low restitution (D from an onset at 0.05 m/s).
        let mut hertz = RotorParams { contact_law: ContactLaw::Restitution, ..nopin.clone() };
        (hertz.wall.n, hertz.wall.k, hertz.wall.e) = (1.5, 3e10, 0.5);
        cases.push(("hertz wall slip", hertz.clone(), u, wall));
        cases.push(("hertz wall rolling", hertz, u, roll));
        let mut hpin = RotorParams { contact_law: ContactLaw::Restitution, ..base.clone() };
        (hpin.pin.n, hpin.pin.k, hpin.pin.e) = (1.5, 1e10, 0.7);
        cases.push(("hertz pin", hpin.clone(), pins, pin));
        hpin.pin = RotorParams::default().pin;
        hpin.pin.e = 0.3;
        cases.push(("restitution pin", hpin, pins, pin));
        for (name, p, u, y) in cases {
            let plant = Plant::new(&p, &u);
            let mem = ContactMemory { onset_speed: [0.05; NC], ..Default::default() };
            let mut g = [0.0; NC];
            plant.penetrations(y[0], y[1], &mut g);
            let touching = g.iter().filter(|&&v| v > 0.0).count();
            let expect = match name {
                "free" => 0,
                "two pins" => 2,
                _ => 1,
            };
            assert_eq!(touching, expect, "{name}: contacts {g:?}");
            let ja = plant.jacobian(&y, &g.map(|v| v > 0.0), &mem);
            let jf = fd_jacobian(&plant, &y, &mem);
            for r in 0..NY {
                let scale = (0..6).map(|c| (ja[r][c] * TYP[c]).abs()).fold(0.0, f64::max);
                for c in 0..6 {
                    let d = ((ja[r][c] - jf[r][c]) * TYP[c]).abs();
                    assert!(
                        d <= 1e-6 * scale + 1e-12,
                        "{name}: J[{r}][{c}] analytic {:e} vs fd {:e} (row scale {scale:e})",
                        ja[r][c],
                        jf[r][c]
                    );
                }
            }
        }
    }
}
