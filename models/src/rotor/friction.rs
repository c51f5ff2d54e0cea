//! Coulomb friction with stick (`friction.law = 1`): the grip of each contact and the force that
//! keeps a sticking contact rolling.
//!
//! Why: the regularised law (`friction.law = 0`) makes a rolling disc creep at |v_t| ~ v_reg |f| /
//! (mu N), with a time constant m_eff v_reg / (mu N) ~ 0.25 us at the wall: a stiff mode that
//! keeps the integrator implicit for as long as the disc rolls. With stick the slip is held at
//! zero by a force solved from the other forces, so nothing is stiff and the explicit steppers
//! take every contact (docs/model.md 2.7).
//!
//! The law, per contact in touch: slipping, f = -mu N sgn(v_t) with the sign of the slip when it
//! began (a smooth field between switches); sticking, f is the force that gives dv_t/dt =
//! -v_t / [`RELAX`] (so v_t = 0 is kept, and the integrator's error on it decays), as long as
//! |f| <= mu N. The switches are events the integrator locates (`integrator/events.rs`): a slip
//! reaching zero either sticks (if the force needed is within mu N) or reverses; a stick whose
//! force reaches mu N slips, opposite to the force it needed (the standard "switch model" of dry
//! friction: Leine, van Campen, van de Vrande, Nonlinear Dyn. 16 (1998) 41).

use super::params::NC;
use serde::{Deserialize, Serialize};

/// Relaxation time of the slip while sticking, s: dv_t/dt = -v_t / RELAX. The slip is zero up to
/// the integrator's error; this returns that error to zero within a few RELAX instead of letting
/// it drift. Slow against the steps in contact (~20-40 us), so it adds no stiffness; short
/// against the whirl (a period of ~12 ms at 500 rad/s), so the slip stays at the tolerance.
pub(crate) const RELAX: f64 = 1e-3;

/// Relative pivot below which the stick solve counts a contact as dependent ([`stick_forces`]).
const PIVOT_FLOOR: f64 = 1e-10;

/// What the friction of one contact does (`friction.law = 1`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Grip {
    /// Not located (a static evaluation, or a contact the integrator has not seen begin): slips
    /// with the sign of the slip at the state evaluated.
    #[default]
    Sign,
    /// Slipping with v_t > 0: f = -mu N.
    Forward,
    /// Slipping with v_t < 0: f = +mu N.
    Backward,
    /// Rolling without slip: f is solved (`stick_forces`).
    Stick,
}

impl Grip {
    /// s in f = -mu N s for a slipping grip at slip `vt` (0 for a sticking one, whose force is
    /// solved apart).
    #[inline(always)]
    pub(crate) fn slip_factor(self, vt: f64) -> f64 {
        match self {
            Grip::Sign => {
                if vt > 0.0 {
                    1.0
                } else if vt < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Grip::Forward => 1.0,
            Grip::Backward => -1.0,
            Grip::Stick => 0.0,
        }
    }

    /// The slipping grip in direction `sign` (> 0 forward).
    pub(crate) fn slipping(sign: f64) -> Grip {
        if sign > 0.0 {
            Grip::Forward
        } else {
            Grip::Backward
        }
    }
}

/// One sticking contact at a state: tangent t = z x n, lever (B to the contact point), slip v_t,
/// and dv_t/dt with every force but its own friction (`rate0`).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Sticking {
    pub j: usize,
    pub t: [f64; 2],
    pub lever: f64,
    pub vt: f64,
    pub rate0: f64,
}

/// How a tangential force at a contact moves the disc: 1/m, 1/I (0 when the spin is prescribed,
/// so the drive takes the moment), the unbalance eps and (sin, cos) of theta.
pub(crate) struct Mobility {
    pub inv_m: f64,
    pub inv_i: f64,
    pub eps: f64,
    pub s: f64,
    pub c: f64,
}

impl Mobility {
    /// Moment about the mass centre C of a unit force along `t` at a contact of lever `lever`
    /// (the lever about B plus the unbalance's, see `Plant::lever_c`).
    #[inline]
    pub(crate) fn moment(&self, t: [f64; 2], lever: f64) -> f64 {
        -self.eps * (self.c * t[1] - self.s * t[0]) + lever
    }

    /// (d a_x, d a_y, d theta'') per unit force along `t` at lever `lever` (the RHS of
    /// `Plant::rhs_sc` is linear in it).
    #[inline]
    pub(crate) fn response(&self, t: [f64; 2], lever: f64) -> [f64; 3] {
        let th = self.moment(t, lever) * self.inv_i;
        [t[0] * self.inv_m + self.eps * self.s * th, t[1] * self.inv_m - self.eps * self.c * th, th]
    }
}

/// d(dv_t,j/dt)/d f_k: how a unit force at sticking contact `k` changes the slip rate at `j`.
#[inline]
fn coupling(mob: &Mobility, sj: &Sticking, sk: &Sticking) -> f64 {
    let [ax, ay, th] = mob.response(sk.t, sk.lever);
    sj.t[0] * ax + sj.t[1] * ay + sj.lever * th
}

/// The friction force of a lone sticking contact ([`stick_forces`] with one).
#[inline]
pub(crate) fn single_stick_force(sk: &Sticking, mob: &Mobility) -> f64 {
    let b = coupling(mob, sk, sk);
    if b != 0.0 {
        (-sk.vt / RELAX - sk.rate0) / b
    } else {
        0.0
    }
}

/// The friction forces (along each t, in the order of `st`) of the sticking contacts `st`: the solution of
/// sum_k B_jk f_k = -v_t,j / RELAX - rate0_j, B_jk = d(dv_t,j/dt)/d f_k (Gaussian elimination
/// with partial pivoting; one contact in practice, at most [`NC`]). B is symmetric positive
/// semi-definite: singular when sticking contacts constrain the same motion (two with parallel
/// tangents and levers, three with a prescribed spin). A pivot below [`PIVOT_FLOOR`] of the
/// largest diagonal entry counts as zero, and its contact's force stays zero: the others carry
/// the constraint, instead of two huge opposing forces.
pub(crate) fn stick_forces(st: &[Sticking], mob: &Mobility) -> [f64; NC] {
    let n = st.len();
    let mut a = [[0.0; NC + 1]; NC];
    for (r, sj) in st.iter().enumerate() {
        for (k, sk) in st.iter().enumerate() {
            a[r][k] = coupling(mob, sj, sk);
        }
        a[r][NC] = -sj.vt / RELAX - sj.rate0;
    }
    let floor = PIVOT_FLOOR * (0..n).map(|k| a[k][k]).fold(0.0, f64::max);
    let mut dead = [false; NC];
    let mut f = [0.0; NC];
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).unwrap_or(k);
        a.swap(k, p);
        if a[k][k].abs() <= floor {
            dead[k] = true;
            continue;
        }
        let pivot = a[k];
        for row in a.iter_mut().take(n).skip(k + 1) {
            let l = row[k] / pivot[k];
            for (x, &pv) in row.iter_mut().zip(&pivot).skip(k) {
                *x -= l * pv;
            }
        }
    }
    for k in (0..n).rev() {
        if dead[k] {
            continue;
        }
        let s: f64 = (k + 1..n).map(|c| a[k][c] * f[c]).sum();
        f[k] = (a[k][NC] - s) / a[k][k];
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc rolling on a flat surface under a tangential push P at its centre (no unbalance,
    /// I = m R^2 / 2): rolling needs a = P / (m + I / R^2) = 2P / (3m), so the friction is
    /// m a - P = -P / 3; the solve gives it, and two contacts give the forces whose responses
    /// cancel both slip rates.
    #[test]
    fn stick_force_of_a_rolling_disc() {
        let (m, r) = (2.0, 0.05);
        let mob = Mobility { inv_m: 1.0 / m, inv_i: 2.0 / (m * r * r), eps: 0.0, s: 0.0, c: 1.0 };
        let push = 3.0;
        // Contact below the centre (n = -y), t = z x n = (1, 0); the push along +x gives
        // dv_t/dt = P / m before friction.
        let one = Sticking { j: 0, t: [1.0, 0.0], lever: r, vt: 0.0, rate0: push / m };
        let f = stick_forces(&[one], &mob);
        assert!((f[0] + push / 3.0).abs() < 1e-12, "{}", f[0]);
        let two = [one, Sticking { j: 1, t: [0.0, 1.0], lever: 0.8 * r, vt: 1e-6, rate0: -0.7 }];
        let f = stick_forces(&two, &mob);
        for (k, sk) in two.iter().enumerate() {
            let mut rate = sk.rate0;
            for (i, si) in two.iter().enumerate() {
                let [ax, ay, th] = mob.response(si.t, si.lever);
                rate += f[i] * (sk.t[0] * ax + sk.t[1] * ay + sk.lever * th);
            }
            assert!((rate + sk.vt / RELAX).abs() < 1e-9, "contact {k}: {rate}");
        }
        // The same contact twice (parallel tangents, equal levers): one carries the force the
        // lone contact needs, the other none, instead of two opposing forces of any size.
        let f = stick_forces(&[one, Sticking { j: 1, ..one }], &mob);
        assert!((f[0] + f[1] + push / 3.0).abs() < 1e-12 && f[0] * f[1] == 0.0, "{f:?}");
    }
}
