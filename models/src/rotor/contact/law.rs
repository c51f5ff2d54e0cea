//! What every contact law provides ([`NormalLaw`]), and what the laws share.
//!
//! A leaf of `contact/`: the law files use it, it uses none of them (no import circle).

use std::f64::consts::PI;

/// Elastic force and slopes of a law at one penetration and rate, for the Jacobian: the elastic
/// force `fe` and its slope `ke` = d fe / d delta, the normal force before the clip at 0 (`nraw`)
/// and its differential d nraw = `a` d delta + `b` d delta_dot.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Slopes {
    pub fe: f64,
    pub ke: f64,
    pub nraw: f64,
    pub a: f64,
    pub b: f64,
}

/// A normal-force law of one kind of contact (wall or pins), with its constants. The plant and
/// the integrator call these instead of matching on the law, so a law lives in one file.
pub(crate) trait NormalLaw: Copy {
    /// The law of a contact that began at penetration rate `v_in`, m/s: a law whose force
    /// depends on the onset takes it here; the others are unchanged.
    fn at_onset(self, v_in: f64) -> Self;

    /// Whether [`NormalLaw::at_onset`] changes the force (an onset then changes f(y)).
    fn remembers_onset(&self) -> bool;

    /// Exponent n of the elastic force K delta^n (1 for a linear spring).
    fn exponent(&self) -> f64;

    /// (Elastic force, normal force N >= 0) at penetration `delta` and rate `ddot`, N.
    fn normal(&self, delta: f64, ddot: f64) -> (f64, f64);

    /// dN/dt at penetration `delta` > 0, rate `ddot` and acceleration `ddot2` of the
    /// penetration, given the elastic force `fe` there (from [`NormalLaw::normal`]), N/s.
    fn rate(&self, delta: f64, ddot: f64, ddot2: f64, fe: f64) -> f64;

    /// The [`Slopes`] at penetration `delta` and rate `ddot`.
    fn slopes(&self, delta: f64, ddot: f64) -> Slopes;

    /// Elastic energy at penetration `delta` > 0, J.
    fn energy(&self, delta: f64) -> f64;

    /// 1/20 of the duration scale of an impact of mass `m` at approach speed `v`, s: the step
    /// after an onset, and the unit of the no-tunnel bounds.
    fn onset_cap(&self, m: f64, v: f64) -> f64;

    /// The force a contact evaluated past its release (`delta` < 0, rate `ddot`) continues with
    /// (see `Plant::contact_force`), tensile: the unclipped law, where it meets N = 0 at
    /// delta = 0 with a kink for the continuation to smooth. None where there is none to smooth
    /// (a power law n > 1), or where the clip acts before delta = 0 (a linear dashpot), so that
    /// the continued law would not meet the force at the release.
    fn past_release(&self, delta: f64, ddot: f64) -> Option<f64>;
}

/// Fraction of the impact's duration scale taken as the onset cap (1/20 of the half-period
/// pi sqrt(m/k)): short enough that an impact does not begin with a run of rejections.
pub(crate) const CAP_FRACTION: f64 = 0.05;

/// The onset cap of a spring of stiffness `k` (exponent 1) on mass `m`: [`CAP_FRACTION`] of the
/// half-period pi sqrt(m/k), any approach speed; infinite without stiffness.
pub(crate) fn spring_cap(m: f64, k: f64) -> f64 {
    if k > 0.0 {
        CAP_FRACTION * PI * (m / k).sqrt()
    } else {
        f64::INFINITY
    }
}
