"""Independent SciPy reference implementation of the rotor plant of docs/model.md (plant).

3-DOF unbalanced Jeffcott/Laval disc with spin, state q = (x, y, theta, vx, vy, omega):

* disc centre B = (x, y), mass centre C = B + eps e(theta), polar inertia I about C;
* shaft -k1 r_B and external damper -c1 v_B acting at B, drive torque T (pure couple);
* retainer wall (gap r0 = R_b - R_d) and up to 8 point-tip pins, penalty contacts
  N = max(0, k delta + c delta_dot), regularised Coulomb friction f = -mu N s(v_t),
  s(v) = v / sqrt(v^2 + v_reg^2), v_t = slip of the disc material at the contact point,
  lever l = R_d - delta (wall) or d (pin), moments about C (docs/model.md, plant).

Integration: scipy.integrate.solve_ivp, DOP853, rtol 1e-8, atol (1e-11, 1e-11, 1e-8, 1e-10, 1e-10,
1e-8) by default, segmented at contact events (terminal events on every penetration crossing zero;
the integration is restarted from the located event state, so no step straddles an onset or a
release; docs/model.md, contact stiffness).

Written plainly (scalar math, no vectorisation) for readability; it is the independent check of
the Rust plant, not a fast simulator.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

# --------------------------------------------------------------------------------------------
# Parameters (docs/model.md, parameters and defaults / Appendix A)

PIN_E = 200e9  # steel, Pa
PIN_D = 0.375 * 0.0254  # pin diameter, m
PIN_A = math.pi * PIN_D**2 / 4.0  # 7.1256e-5 m^2
T_MIN = 6.757406e-3  # N m (docs/model.md, derived quantities)
ATOL_DEFAULT = (1e-11, 1e-11, 1e-8, 1e-10, 1e-10, 1e-8)
RTOL_DEFAULT = 1e-8


def l_min(n_pins: int, R_b: float = 0.055, R_d: float = 0.050) -> float:
    """Minimum protrusion of n equal pins (docs/model.md, pin geometry)."""
    r0 = R_b - R_d
    a = math.pi / n_pins
    return R_b - r0 * math.cos(a) - math.sqrt(R_d**2 - (r0 * math.sin(a)) ** 2)


L_PIN_DEFAULT = 1.1 * l_min(4)  # 1.74859e-3 m
K_PIN_DEFAULT = PIN_E * PIN_A / L_PIN_DEFAULT  # 8.1501e9 N/m


@dataclass
class Params:
    m: float = 2.46
    R_d: float = 0.050
    R_b: float = 0.055
    eps: float = 1.0e-3
    k1: float = 482.54
    c1: float = 0.012
    I: float | None = None  # None -> m R_d^2 / 2
    wall: bool = True  # False removes the wall altogether (oracle O2)
    k_w: float = 1e8
    zeta_w: float = 0.0
    mu_w: float = 0.56
    pin_angles: list = field(default_factory=lambda: [0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi])
    pin_protrusions: list = field(default_factory=lambda: [L_PIN_DEFAULT] * 4)
    K_p: float = K_PIN_DEFAULT
    zeta_p: float = 0.0
    mu_p: float = 0.08
    v_reg: float = 1e-3
    torque: float = 0.0

    def __post_init__(self):
        if self.I is None:
            self.I = 0.5 * self.m * self.R_d**2
        if len(self.pin_angles) != len(self.pin_protrusions):
            raise ValueError("pin_angles and pin_protrusions must have equal length")
        if len(self.pin_angles) > 8:
            raise ValueError("at most 8 pins")

    @property
    def r0(self) -> float:
        return self.R_b - self.R_d

    @property
    def c_w(self) -> float:
        return 2.0 * self.zeta_w * math.sqrt(self.k_w * self.m)

    @property
    def c_p(self) -> float:
        return 2.0 * self.zeta_p * math.sqrt(self.K_p * self.m)


@dataclass
class Contact:
    """One active contact, as evaluated at one state."""

    kind: str  # "wall" or "pin"
    index: int  # pin index (0-based), -1 for the wall
    delta: float  # penetration, m (> 0)
    delta_dot: float  # penetration rate, m/s
    N: float  # normal force magnitude (>= 0), N
    v_t: float  # slip speed of the disc material at the contact point, m/s
    f: float  # friction force along t_hat, N
    Fx: float  # total contact force on the disc, N
    Fy: float
    tau: float  # moment about the mass centre C, N m
    k: float  # contact stiffness (for the potential energy)


class ReferencePlant:
    def __init__(self, p: Params):
        self.p = p
        self.nfev = 0
        # pin tip positions P_i = (R_b - L_i)(cos a_i, sin a_i)
        self.tips = [
            ((p.R_b - L) * math.cos(a), (p.R_b - L) * math.sin(a))
            for a, L in zip(p.pin_angles, p.pin_protrusions)
        ]

    # ---------------------------------------------------------------- gap functions
    def penetrations(self, q):
        """[wall delta, pin_1 delta, ...]; contact where > 0. The wall entry is -inf if no wall."""
        x, y = q[0], q[1]
        out = [math.hypot(x, y) - self.p.r0 if self.p.wall else -math.inf]
        for px, py in self.tips:
            out.append(self.p.R_d - math.hypot(px - x, py - y))
        return out

    # ---------------------------------------------------------------- contact forces
    def s(self, v):
        return v / math.sqrt(v * v + self.p.v_reg * self.p.v_reg)

    def contacts(self, q):
        """All active contacts (wall + pins) at state q (docs/model.md, contacts)."""
        p = self.p
        x, y, th, vx, vy, om = q
        cth, sth = math.cos(th), math.sin(th)
        out = []
        # wall
        r = math.hypot(x, y)
        if p.wall and r > p.r0:
            nx, ny = x / r, y / r
            delta = r - p.r0
            ddot = nx * vx + ny * vy
            N = max(0.0, p.k_w * delta + p.c_w * ddot)
            tx, ty = -ny, nx
            ell = p.R_d - delta
            v_t = tx * vx + ty * vy + om * ell
            f = -p.mu_w * N * self.s(v_t)
            Fx = -N * nx + f * tx
            Fy = -N * ny + f * ty
            tau = ell * f - p.eps * (cth * Fy - sth * Fx)
            out.append(Contact("wall", -1, delta, ddot, N, v_t, f, Fx, Fy, tau, p.k_w))
        # pins
        for i, (px, py) in enumerate(self.tips):
            dx, dy = px - x, py - y
            d = math.hypot(dx, dy)
            if d < p.R_d:
                ux, uy = dx / d, dy / d
                delta = p.R_d - d
                ddot = ux * vx + uy * vy
                N = max(0.0, p.K_p * delta + p.c_p * ddot)
                tx, ty = -uy, ux
                v_t = tx * vx + ty * vy + om * d
                f = -p.mu_p * N * self.s(v_t)
                Fx = -N * ux + f * tx
                Fy = -N * uy + f * ty
                tau = d * f - p.eps * (cth * Fy - sth * Fx)
                out.append(Contact("pin", i, delta, ddot, N, v_t, f, Fx, Fy, tau, p.K_p))
        return out

    # ---------------------------------------------------------------- equations of motion
    def rhs(self, t, q):
        """docs/model.md, equations of motion."""
        self.nfev += 1
        p = self.p
        x, y, th, vx, vy, om = q
        cth, sth = math.cos(th), math.sin(th)
        # forces acting at B: shaft and damper
        Fx = -p.k1 * x - p.c1 * vx
        Fy = -p.k1 * y - p.c1 * vy
        # moment about C of the forces acting at B (B - C = -eps e)
        tau = -p.eps * (cth * Fy - sth * Fx)
        for c in self.contacts(q):
            Fx += c.Fx
            Fy += c.Fy
            tau += c.tau
        thdd = (p.torque + tau) / p.I
        xdd = Fx / p.m + p.eps * (om * om * cth + thdd * sth)
        ydd = Fy / p.m + p.eps * (om * om * sth - thdd * cth)
        return [vx, vy, om, xdd, ydd, thdd]

    # ---------------------------------------------------------------- invariants
    def energy(self, q):
        """E = 1/2 m |v_C|^2 + 1/2 I om^2 + 1/2 k1 |r_B|^2 + sum 1/2 k delta^2 (docs/model.md, energy)."""
        p = self.p
        x, y, th, vx, vy, om = q
        vcx = vx - p.eps * om * math.sin(th)
        vcy = vy + p.eps * om * math.cos(th)
        E = 0.5 * p.m * (vcx * vcx + vcy * vcy) + 0.5 * p.I * om * om + 0.5 * p.k1 * (x * x + y * y)
        for c in self.contacts(q):
            E += 0.5 * c.k * c.delta * c.delta
        return E

    def angular_momentum(self, q):
        """L_O = m (r_C x v_C).z + I om."""
        p = self.p
        x, y, th, vx, vy, om = q
        rcx = x + p.eps * math.cos(th)
        rcy = y + p.eps * math.sin(th)
        vcx = vx - p.eps * om * math.sin(th)
        vcy = vy + p.eps * om * math.cos(th)
        return p.m * (rcx * vcy - rcy * vcx) + p.I * om

    # ---------------------------------------------------------------- integration
    def _solve(self, t0, t1, q, teval, events, rtol, atol, max_step, first_step):
        return solve_ivp(
            self.rhs,
            (t0, t1),
            q,
            method="DOP853",
            t_eval=teval,
            events=events,
            rtol=rtol,
            atol=np.array(atol),
            max_step=max_step,
            first_step=first_step,
        )

    def simulate(
        self,
        q0,
        t_end,
        dt_out=1e-3,
        rtol=RTOL_DEFAULT,
        atol=ATOL_DEFAULT,
        max_step_free=np.inf,
        max_step_contact=np.inf,
        first_step_restart=1e-6,
        verbose=False,
    ):
        """Integrate from t = 0 to t_end, segmented at contact onsets and releases.

        Returns a Result with the states on the output grid k*dt_out, the contact events, the
        local maxima of r (located exactly as roots of r_dot) and solver counters.
        """
        t_wall0 = time.perf_counter()
        t_cpu0 = time.process_time()
        self.nfev = 0
        n_c = 1 + len(self.tips)
        n_out = int(round(t_end / dt_out))
        grid = np.arange(n_out + 1) * dt_out
        grid = grid[grid <= t_end * (1 + 1e-12)]
        q = np.array(q0, dtype=float)
        t = 0.0
        active = [d > 0.0 for d in self.penetrations(q)]
        T_out = [np.array([0.0])]
        Y_out = [q.reshape(6, 1).copy()]
        events = []  # (t, kind, index, "onset"/"release")
        rmax_t, rmax_v = [], []
        n_seg = 0

        while t < t_end:
            n_seg += 1

            # one terminal event per contact, watching only the crossing that changes its state
            def make_gap(j):
                def g(tt, yy):
                    return self.penetrations(yy)[j]

                g.terminal = True
                g.direction = -1.0 if active[j] else 1.0
                return g

            evs = [make_gap(j) for j in range(n_c) if (j > 0 or self.p.wall)]
            idx = [j for j in range(n_c) if (j > 0 or self.p.wall)]

            def rdot(tt, yy):  # local maxima of r: x vx + y vy crosses zero downward
                return yy[0] * yy[3] + yy[1] * yy[4]

            rdot.terminal = False
            rdot.direction = -1.0
            teval = grid[(grid > t) & (grid <= t_end)]
            with warnings.catch_warnings():
                # rejected trial steps that sink deep into a stiff contact overflow harmlessly
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = self._solve(
                    t, t_end, q, teval, evs + [rdot], rtol, atol,
                    max_step_contact if any(active) else max_step_free,
                    # after a contact event start small: the automatic initial-step guess probes
                    # with an Euler step that may sink deep into a stiff contact
                    min(first_step_restart, t_end - t) if n_seg > 1 else None,
                )
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
            sol_t = np.asarray(sol.t, dtype=float)
            if sol_t.size:
                T_out.append(sol_t)
                Y_out.append(np.asarray(sol.y, dtype=float).reshape(6, -1))
            rmax_t.extend(sol.t_events[-1].tolist())
            for yy in sol.y_events[-1]:
                rmax_v.append(math.hypot(yy[0], yy[1]))
            if sol.status == 1:  # a terminal contact event
                t_ev = min(te[0] for te in sol.t_events[:-1] if te.size)
                for k, j in enumerate(idx):
                    te = sol.t_events[k]
                    if te.size and te[0] == t_ev:
                        q = sol.y_events[k][0].copy()
                        active[j] = not active[j]
                        events.append(
                            (
                                t_ev,
                                "wall" if j == 0 else "pin",
                                j - 1,
                                "onset" if active[j] else "release",
                            )
                        )
                        if verbose:
                            print(f"  t={t_ev:.9f} {events[-1][1]}{j} {events[-1][3]}")
                t = t_ev
            else:
                t = t_end
                q = np.asarray(sol.y)[:, -1].copy() if sol_t.size else q

        T = np.concatenate(T_out)
        Y = np.concatenate(Y_out, axis=1)
        return Result(
            t=T,
            y=Y,
            events=events,
            rmax_t=np.array(rmax_t),
            rmax_r=np.array(rmax_v),
            nfev=self.nfev,
            n_segments=n_seg,
            wall_time=time.perf_counter() - t_wall0,
            cpu_time=time.process_time() - t_cpu0,
            plant=self,
        )


@dataclass
class Result:
    t: np.ndarray
    y: np.ndarray  # (6, n)
    events: list
    rmax_t: np.ndarray
    rmax_r: np.ndarray
    nfev: int
    n_segments: int
    wall_time: float
    cpu_time: float
    plant: ReferencePlant

    @property
    def r(self):
        return np.hypot(self.y[0], self.y[1])

    def impacts(self, kind):
        return sum(1 for e in self.events if e[1] == kind and e[3] == "onset")

    def max_r(self):
        """True maximum of r (grid points and located local maxima)."""
        m = float(self.r.max())
        if self.rmax_r.size:
            m = max(m, float(self.rmax_r.max()))
        return m

    def energy(self):
        return np.array([self.plant.energy(self.y[:, k]) for k in range(self.y.shape[1])])

    def angular_momentum(self):
        return np.array(
            [self.plant.angular_momentum(self.y[:, k]) for k in range(self.y.shape[1])]
        )


if __name__ == "__main__":  # tiny smoke run
    pl = ReferencePlant(Params(torque=5 * T_MIN))
    res = pl.simulate([0, 0, 0, 0, 0, 0], 1.0)
    print(res.wall_time, res.nfev, res.n_segments, res.max_r(), res.y[5, -1], res.impacts("pin"))
