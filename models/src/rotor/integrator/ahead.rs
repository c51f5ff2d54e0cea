//! A free-flight step taken past the communication point.
//!
//! Why: in free flight the error allows DOPRI5 steps of ~9 ms, but a step that must end on every
//! 1 ms communication point takes ~9 times as many. With no contact located and the error well
//! within the tolerance ([`ERR_AHEAD`]), the step is taken whole; the state at each
//! communication point inside it is its dense output, and the next calls, with the same inputs,
//! read on along the same step before stepping on from its end. A step that could reach a
//! contact (beyond no_tunnel's clear horizon) is searched for events as any step is; one that
//! finds an event is dropped and the call's steps end on the point (the event is located
//! there), so a step ahead never holds an event: no contact is active in it. Near inserted pins
//! (most of the flagship's free flight) the clear horizon is short, and this is what lets those
//! steps go past the point too: 11 % fewer instructions on 32 S11 run-ups.
//! The ODE is the one the held inputs define, so this is the solution a step ending on the point
//! would have given, to the tolerance; inputs that change drop the step, and the integration goes
//! on from the state at the point. The accounts need only r_max and the whirl travel there (no
//! contact is active): the step's largest radius is found once and counted when the point
//! passes it, and the travel is added from point to point.

use super::diagnostics::{golden_max, whirl_travel};
use super::trial::{dp_eval, Dense, Trial};
use super::{Integrator, Y};
use serde::{Deserialize, Serialize};

/// The step, from its start `t0` over `h`, and where the last call left it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Ahead {
    t0: f64,
    h: f64,
    /// DOPRI5's dense output of the step (the only method that steps ahead).
    rcont: [Y; 5],
    y1: Y,
    f1: Y,
    sc1: (f64, f64),
    /// Largest r^2 inside the step and where (s in (0, 1)), if r^2 has a maximum inside.
    peak: Option<(f64, f64)>,
    /// The last call's end: its time, its fraction of the step and the state handed out there.
    t_at: f64,
    s_at: f64,
    y_at: Y,
}

impl Ahead {
    /// Every number finite, the step positive and the fraction reached within it (a restored
    /// state is checked so).
    pub(super) fn is_valid(&self) -> bool {
        let nums = [self.t0, self.h, self.sc1.0, self.sc1.1, self.t_at, self.s_at];
        let arrays = self.rcont.iter().chain([&self.y1, &self.f1, &self.y_at]).flatten();
        let peak = self.peak.is_none_or(|(r2, s)| r2.is_finite() && (0.0..=1.0).contains(&s));
        nums.iter().chain(arrays).all(|v| v.is_finite())
            && self.h > 0.0
            && (0.0..=1.0).contains(&self.s_at)
            && peak
    }
}

/// What [`Integrator::resume_ahead`] did.
pub(super) enum Resumed {
    /// The call ends inside the step: `t`, `y` are set, nothing else to do.
    Done,
    /// The step is over: `t`, `y` are at its end, with its f and (sin, cos) of theta.
    AtEnd(Y, (f64, f64)),
    /// No step ahead (or not one for this state): integrate as usual.
    No,
}

fn r2(q: &Y) -> f64 {
    q[0] * q[0] + q[1] * q[1]
}

impl Ahead {
    fn at(&self, s: f64) -> Y {
        std::array::from_fn(|i| dp_eval(&self.rcont, s, i))
    }

    /// The whirl angle travelled along the step from where the last call left it to `s`.
    fn travel_to(&self, s: f64, q: &Y) -> f64 {
        whirl_travel(&self.y_at, q, |u| {
            let p = self.at(self.s_at + u * (s - self.s_at));
            (p[0], p[1], p[0] * p[4] - p[1] * p[3])
        })
    }

    /// Move along the step to `t_end` (inside it), raising `r_max` to the largest radius on the
    /// way and adding the whirl angle travelled.
    fn read(&mut self, (r_max, travel): (&mut f64, &mut f64), t: &mut f64, y: &mut Y, t_end: f64) {
        let s = (t_end - self.t0) / self.h;
        let q = self.at(s);
        *travel += self.travel_to(s, &q);
        let mut m = *r_max * *r_max;
        m = m.max(r2(&q));
        if let Some((sp, v)) = self.peak {
            if sp > self.s_at && sp <= s {
                m = m.max(v);
            }
        }
        *r_max = m.sqrt();
        (self.t_at, self.s_at, self.y_at) = (t_end, s, q);
        *t = t_end;
        *y = q;
    }
}

/// Largest error (in tolerances) of the last accepted DOPRI5 step for the next one to go past
/// the point. The points inside are read from the 4th-order dense output, whose error is of the
/// size of the step's error estimate, where a step ending on the point carries the 5th-order
/// solution, far more accurate: so only steps well below the tolerance go past. Measured (O2's
/// set-up at rtol 1e-10, 10 ms points; the first 1.4 s of S11 in 1 ms calls): no gate, O2's energy
/// drift at the points 1.23e-9 (its oracle: 1e-9), S11 177 steps; 0.3: 9.1e-10, 198 steps; 0.1:
/// 6.45e-10, 247 steps; steps ending on every point: 6.44e-10, 1 402 steps.
const ERR_AHEAD: f64 = 0.1;

impl Integrator {
    /// Whether the next step may go past the point: in DOPRI5, no contact located, and the last
    /// step far below the tolerance. A step that can reach a contact (longer than the clear
    /// horizon) is searched for events as any other; one that finds an event does not go past
    /// (see [`Integrator::advance`]).
    pub(super) fn ahead_ok(&self) -> bool {
        self.method == super::Method::Explicit && !self.any_active() && self.err_last() <= ERR_AHEAD
    }

    /// Keep the accepted DOPRI5 trial `tr` of size `h` from (`t0`, `y0`) as a step ahead, and
    /// hand out its state at `t_end` inside it in `t`, `y`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn keep_ahead(
        &mut self,
        tr: &Trial,
        y0: &Y,
        t0: f64,
        h: f64,
        t: &mut f64,
        y: &mut Y,
        t_end: f64,
    ) {
        let Dense::Dp(rcont) = tr.dense else { unreachable!("only DOPRI5 steps ahead") };
        // r^2 has an interior maximum where its rate (2 r . v) turns from rising to falling.
        let rate = |q: &Y| q[0] * q[3] + q[1] * q[4];
        let (v0, v1) = (rate(y0), rate(&tr.y1));
        let mut a = Ahead {
            t0,
            h,
            rcont,
            y1: tr.y1,
            f1: tr.f1,
            sc1: tr.sc1,
            peak: None,
            t_at: t0,
            s_at: 0.0,
            y_at: *y0,
        };
        if v0 > 0.0 && v1 < 0.0 {
            a.peak = Some(golden_max(|s| r2(&a.at(s))));
        }
        a.read((&mut self.r_max, &mut self.whirl_travel), t, y, t_end);
        self.ahead = Some(a);
    }

    /// Go on along the step ahead, if the last call left one and this call starts where it ended
    /// (the owner drops it when the inputs change). In place: the step is some 600 bytes, and
    /// moving it in and out of its `Option` every call was a fifth of a free-flight call's work.
    pub(super) fn resume_ahead(&mut self, t: &mut f64, y: &mut Y, t_end: f64) -> Resumed {
        let Some(a) = self.ahead.as_mut() else { return Resumed::No };
        if a.t_at != *t || a.y_at != *y {
            self.ahead = None;
            return Resumed::No;
        }
        if t_end < a.t0 + a.h * (1.0 - super::END_ROUND) {
            a.read((&mut self.r_max, &mut self.whirl_travel), t, y, t_end);
            return Resumed::Done;
        }
        // The rest of the step: its end and any maximum after the last point.
        let mut m = (self.r_max * self.r_max).max(r2(&a.y1));
        if let Some((sp, v)) = a.peak {
            if sp > a.s_at {
                m = m.max(v);
            }
        }
        self.r_max = m.sqrt();
        self.whirl_travel += a.travel_to(1.0, &a.y1);
        // A call that ends within rounding of the step's end (on either side) ends there.
        let t1 = a.t0 + a.h;
        *t = if t_end - t1 <= super::END_ROUND * a.h { t_end } else { t1 };
        *y = a.y1;
        let done = Resumed::AtEnd(a.f1, a.sc1);
        self.ahead = None;
        done
    }
}
