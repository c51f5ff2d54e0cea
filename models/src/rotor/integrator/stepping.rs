//! The parts of one step of [`Integrator::advance`]: the start of a call, the step's size, its
//! trial, a rejection, the switch the trial meets (an onset, a release, a grip), the switches
//! at the end of an accepted step, and the method for the next step.

use super::ahead::Resumed;
use super::events::Passed;
use super::trial::{Angle, Tol, Trial};
use super::{
    time_res, Integrator, Mat, Method, Plant, END_AHEAD, END_ROUND, END_STRETCH, ERR_KINK, ERR_NON_FINITE,
    FREE_HOLD, H_INIT, H_MAX, NC, Y,
};

/// What the steps of one `advance` call carry from one to the next.
pub(super) struct Call {
    /// f(y) at the current state (FSAL).
    pub(super) f0: Y,
    /// theta at the current state, with its sine and cosine.
    pub(super) a0: Angle,
    /// The Jacobian at the current state, for RODAS5 (None: to evaluate).
    pub(super) jac: Option<Mat>,
    /// A located switch: (the time the redone step ends on, the switch's index).
    pub(super) pending: Option<(f64, usize)>,
    /// A step past the point met a contact: this call's steps end on the point.
    pub(super) ahead_found_event: bool,
    /// Grips switched at the start of the step: their own switches are not looked for again
    /// until a step is accepted (a force exactly at mu N could otherwise flip one back and forth
    /// at one instant, or two contacts each other's).
    pub(super) regripped: [bool; NC],
}

/// The size of the next step and where it ends.
pub(super) struct Plan {
    /// Step size, s.
    pub(super) h: f64,
    /// The step ends on the communication point.
    pub(super) to_end: bool,
    /// The step goes past the point (free flight, see `ahead.rs`).
    pub(super) past: bool,
    /// Below this step size no contact can be reached (see `no_tunnel`).
    pub(super) clear: f64,
}

/// What a trial's switch search asks for.
pub(super) enum Switch {
    /// The step is to be tried again (a switch inside it, or at its start, now applied).
    Redo,
    /// A switch at the step's end: accept, then apply switch `j` there.
    AtEnd(usize),
    /// No switch in the step.
    None,
}

impl Integrator {
    /// The start of a call from `*t`: a step taken past the last point read on (None when it
    /// ends this call), the contact set and grips checked, and f(y) with the angle, from the
    /// last call or the step ahead when they end here (FSAL).
    #[inline(always)]
    pub(super) fn start_call(
        &mut self,
        plant: &Plant,
        t: &mut f64,
        y: &mut Y,
        t_end: f64,
    ) -> Option<(Y, Angle)> {
        let resumed = self.resume_ahead(t, y, t_end);
        if let Resumed::Done = resumed {
            // Inside a step past the last point: no contact is active in it (see `ahead.rs`).
            self.peak = [0.0; NC];
            self.end = None;
            return None;
        }
        let events = self.stats.events;
        self.sync_contacts(plant, *t, y);
        if plant.coulomb() && !self.end.as_ref().is_some_and(|e| e.y == *y) {
            // The inputs (a load, a torque, a prescribed spin) or the state may have moved a grip
            // out of its cone since the last call, which did not end here with these inputs.
            self.check_grips(plant, y);
        }
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        self.peak = g.map(|gj| gj.max(0.0));
        // FSAL across calls: the last call ended where this one starts, with the same plant;
        // or the step ahead ended inside this call.
        let start = match (resumed, self.end.take()) {
            (Resumed::AtEnd(f, (s, c)), _) if self.stats.events == events => (f, Angle { theta: y[2], s, c }),
            (Resumed::No, Some(e)) if e.y == *y && self.stats.events == events => {
                (e.f, Angle { theta: y[2], s: e.s, c: e.c })
            }
            _ => (self.f(plant, y), Angle::new(y[2])),
        };
        if self.h.is_nan() || self.h <= 0.0 {
            self.h = H_INIT;
        }
        Some(start)
    }

    /// The next step from `t`: the controller's size within the contacts' caps, cut to a
    /// pending switch or the communication point, or taken past the point in free flight.
    #[inline(always)]
    pub(super) fn plan_step(
        &self,
        plant: &Plant,
        rtol: f64,
        c: &Call,
        t: f64,
        y: &Y,
        t_end: f64,
    ) -> Result<Plan, String> {
        let remaining = t_end - t;
        let (mut to_end, mut past) = (false, false);
        // A pending switch sets the step, and its search runs whatever `clear` is: no caps.
        let (mut h, clear) = match c.pending {
            Some((te, _)) => (te - t, 0.0),
            None => {
                let h_max = self.h.min(H_MAX);
                let (tunnel, clear) = self.no_tunnel(plant, y, &c.f0, h_max);
                (h_max.min(tunnel).min(self.grade(plant, y, rtol)), clear)
            }
        };
        if c.pending.is_none() {
            if h > remaining * (1.0 + END_AHEAD) && !c.ahead_found_event && self.ahead_ok() {
                // No contact located: the whole step, past the point (see `ahead.rs`).
                past = true;
            } else if h >= remaining * (1.0 - END_ROUND) || remaining - h < END_STRETCH * h {
                h = remaining;
                to_end = true;
            }
        }
        if h.is_nan() || h <= time_res(t) {
            return Err(format!("rotor: step size underflow (h = {h:e}) at t = {t}"));
        }
        Ok(Plan { h, to_end, past, clear })
    }

    /// A trial step of size `h` by the current method (None: RODAS5's stage solve failed).
    #[inline(always)]
    pub(super) fn trial(&mut self, plant: &Plant, tol: &Tol, c: &mut Call, y: &Y, h: f64) -> Option<Trial> {
        match self.method {
            Method::Explicit => Some(self.dopri(plant, tol, &c.a0, y, &c.f0, h)),
            Method::Explicit8 => Some(self.dop853(plant, tol, &c.a0, y, &c.f0, h)),
            Method::Rosenbrock => {
                if c.jac.is_none() {
                    c.jac = Some(self.jacobian(plant, &c.a0, y));
                }
                let j = c.jac.as_ref().expect("set above");
                self.rodas(plant, tol, &c.a0, y, &c.f0, j, h)
            }
        }
    }

    /// The current method's step-size control after a step of size `h` with error `err`.
    #[inline(always)]
    pub(super) fn control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        match self.method {
            Method::Explicit => self.dp_control(h, err, accepted),
            Method::Explicit8 => self.dp8_control(h, err, accepted),
            Method::Rosenbrock => self.ros_control(h, err, accepted),
        }
    }

    /// A rejected trial of size `h` with error `err` (infinite: not finite at all): a smaller
    /// step, and RODAS5 where DOP853 met the friction's kink.
    #[inline(always)]
    pub(super) fn reject(&mut self, plant: &Plant, h: f64, err: f64, c: &mut Call) {
        self.stats.rejected += 1;
        let err = if err.is_finite() { err } else { ERR_NON_FINITE };
        self.h = self.control(h, err, false);
        if self.method == Method::Explicit8 && err > ERR_KINK && !plant.coulomb() {
            // Not a step a bit too long: the slip reached its kink at zero (a slow disc), where
            // the friction is stiff. RODAS5 takes the rest of the impact.
            self.set_method(Method::Rosenbrock);
            c.jac = None;
        }
        self.rejected_last = true;
        c.pending = None;
    }

    /// The earliest switch in the accepted trial `tr` from `t` (the step the trial ends on,
    /// `event_j`, passed over): a switch at its start is applied and the step redone, one inside
    /// it becomes the pending end of a shorter step, one at its end is applied after it.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn switch_in(
        &mut self,
        plant: &Plant,
        tr: &Trial,
        c: &mut Call,
        event_j: Option<usize>,
        plan: &Plan,
        t: f64,
        y: &Y,
    ) -> Switch {
        let h = plan.h;
        // No contact located and none within reach (see `no_tunnel`): no switch to look for.
        let search = event_j.is_some() || h > plan.clear || self.any_active();
        let passed = Passed { event: event_j, grips: c.regripped };
        let Some((s, j)) = search.then(|| self.find_event(plant, tr, &c.a0, h, t, &passed)).flatten() else {
            return Switch::None;
        };
        if plan.past {
            // Events are handled on steps that end on the point (or before it): redo.
            c.ahead_found_event = true;
            return Switch::Redo;
        }
        let tol_s = time_res(t) / h;
        if s <= 2.0 * tol_s {
            // The switch is at the start of the step: retry from the same state with the new
            // contact set, and the Jacobian of that set.
            if j >= NC {
                self.regrip(plant, j - NC, y);
                // The friction force jumps at a switch of grip: f(y) of the new one.
                c.f0 = self.fs(plant, &c.a0, y);
                c.regripped[j - NC] = true;
            } else {
                self.flip(plant, j, !self.active[j], t, y);
                self.cap_after_onset(plant, j);
            }
            c.jac = None;
            return Switch::Redo;
        }
        if s < 1.0 - tol_s {
            c.pending = Some((t + s * h, j));
            return Switch::Redo;
        }
        Switch::AtEnd(j)
    }

    /// The switches an accepted step ended on, applied at its end (`t`, `y`), with f(y) after
    /// them where they change it.
    #[inline(always)]
    pub(super) fn switch_at_end(
        &mut self,
        plant: &Plant,
        js: [Option<usize>; 2],
        c: &mut Call,
        t: f64,
        y: &Y,
    ) {
        for j in js.into_iter().flatten() {
            if j >= NC {
                self.regrip(plant, j - NC, y);
                c.f0 = self.fs(plant, &c.a0, y);
                continue;
            }
            self.flip(plant, j, !self.active[j], t, y);
            self.cap_after_onset(plant, j);
            if self.active[j] && plant.onset_sets_force(j) {
                // The onset set this contact's damping: f(y) with it, for the next step.
                c.f0 = self.f(plant, y);
            } else if plant.coulomb() {
                // The contact's grip began with it (and a damped law's force with it).
                c.f0 = self.fs(plant, &c.a0, y);
            }
        }
    }

    /// The method for the step after an accepted one of size `h`, by the contacts now active.
    #[inline(always)]
    pub(super) fn choose_method(&mut self, plant: &Plant, y: &Y, h: f64) {
        match self.method {
            // The wall is handed to RODAS5 at once (a slip below v_reg is stiff, and a
            // chattering or rolling contact is RODAS5's work); a pin impact to DOP853 while the
            // disc slides on it, to RODAS5 if its slip is near zero.
            // With Coulomb friction and stick nothing is stiff: DOP853 takes every contact,
            // DOPRI5 the flight between (a hold in DOP853 between a chattering wall's bounces,
            // as RODAS5 has, cost 10 % more evaluations on the no-pin run-up).
            Method::Explicit | Method::Explicit8 if plant.coulomb() => {
                self.set_method(if self.any_active() { Method::Explicit8 } else { Method::Explicit });
            }
            Method::Explicit | Method::Explicit8 => {
                if self.active[0] || (self.any_active() && self.slip_stiff(plant, y, self.h)) {
                    self.set_method(Method::Rosenbrock);
                } else if self.any_active() {
                    self.set_method(Method::Explicit8);
                } else {
                    self.set_method(Method::Explicit);
                }
            }
            Method::Rosenbrock => {
                // Chattering contact returns within milliseconds: stay implicit until the disc
                // has been free for a while.
                if self.any_active() {
                    self.free_time = 0.0;
                } else {
                    self.free_time += h;
                    if self.free_time > FREE_HOLD {
                        self.set_method(Method::Explicit);
                    }
                }
            }
        }
    }
}
