//! The linear contact law (`contact.law = 0`): a spring-dashpot, N = max(0, k delta + c delta_dot)
//! with c = 2 zeta sqrt(k m) (docs/model.md, contacts).

use super::law::{spring_cap, NormalLaw, Slopes};

/// Constants of the linear law for one kind of contact.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Linear {
    /// Stiffness k, N/m.
    k: f64,
    /// Damping c, N s/m.
    c: f64,
    /// The onset cap, which does not depend on the approach speed (kept: a square root).
    cap: f64,
}

impl Linear {
    /// The law of stiffness `k` and damping ratio `zeta` on the disc's mass `m`.
    pub(crate) fn new(k: f64, zeta: f64, m: f64) -> Linear {
        Linear { k, c: 2.0 * zeta * (k * m).sqrt(), cap: spring_cap(m, k) }
    }
}

impl NormalLaw for Linear {
    #[inline(always)]
    fn at_onset(self, _v_in: f64) -> Self {
        self
    }

    #[inline(always)]
    fn remembers_onset(&self) -> bool {
        false
    }

    #[inline(always)]
    fn exponent(&self) -> f64 {
        1.0
    }

    #[inline(always)]
    fn normal(&self, delta: f64, ddot: f64) -> (f64, f64) {
        let fe = self.k * delta;
        (fe, (fe + self.c * ddot).max(0.0))
    }

    #[inline(always)]
    fn rate(&self, _delta: f64, ddot: f64, ddot2: f64, _fe: f64) -> f64 {
        self.k * ddot + self.c * ddot2
    }

    #[inline(always)]
    fn slopes(&self, delta: f64, ddot: f64) -> Slopes {
        let fe = self.k * delta;
        Slopes { fe, ke: self.k, nraw: fe + self.c * ddot, a: self.k, b: self.c }
    }

    #[inline(always)]
    fn energy(&self, delta: f64) -> f64 {
        0.5 * self.k * delta * delta
    }

    #[inline(always)]
    fn onset_cap(&self, _m: f64, _v: f64) -> f64 {
        self.cap
    }

    /// Undamped, k delta continues smoothly through delta = 0 (the clip is the only kink).
    /// Damped, k delta + c delta_dot reaches 0 before delta = 0 on the way out: the clip acts
    /// inside the contact, and its continuation would not meet N = 0 at the release.
    #[inline(always)]
    fn past_release(&self, delta: f64, _ddot: f64) -> Option<f64> {
        (self.c == 0.0).then_some(self.k * delta)
    }
}
