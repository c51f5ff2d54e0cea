"""S8 / S2 whirl-ratio cross-check: SciPy reference_plant.py vs rotor.fmu (fmpy).

Usage:
  /tmp/venv/bin/python benches/compare/whirl/run_whirl.py --case S8 --side ref --rtol 1e-8
  /tmp/venv/bin/python benches/compare/whirl/run_whirl.py --case S2_1 --side fmu --rtol 1e-10
Options: --zeta (wall damping ratio, default 0), --vreg, --eps, --lever Rd (ref only), --out DIR.
Writes <out>/<case>_<side>_rtol<..>_z<..>.npz with t, x, y, theta, vx, vy, omega on a 1e-4 s
grid plus the list of wall onsets (reference: located events; FMU: impacts.wall counter).
"""
import argparse, math, os, sys, time
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from reference_plant import Params, ReferencePlant, ATOL_DEFAULT  # noqa: E402

FMU = os.path.normpath(os.path.join(HERE, "..", "..", "..", "target", "fmu", "rotor.fmu"))
R0 = 0.005
CASES = {
    # name: (q0, t_end, k1, c1)
    "S8": ((0.0, 0.9 * R0, 0.0, -0.1, 0.0, 2 * math.pi * 3.2), 2.0, 482.54, 0.012),
    "S2_1": ((0.0, 0.0, 0.0, 0.05, 0.02, 2 * math.pi * 1.0), 3.0, 0.0, 0.0),
    "S2_2": ((0.0, 0.0, 0.0, 0.05, 0.02, 2 * math.pi * 2.0), 3.0, 0.0, 0.0),
}
DT = 1e-4


def _contacts_lever_Rd(self, q):
    """Wall contact with lever l = R_d instead of R_d - delta (no pins in these runs)."""
    from reference_plant import Contact
    p = self.p
    x, y, th, vx, vy, om = q
    cth, sth = math.cos(th), math.sin(th)
    r = math.hypot(x, y)
    if not (p.wall and r > p.r0):
        return []
    nx, ny = x / r, y / r
    delta = r - p.r0
    ddot = nx * vx + ny * vy
    N = max(0.0, p.k_w * delta + p.c_w * ddot)
    tx, ty = -ny, nx
    ell = p.R_d
    v_t = tx * vx + ty * vy + om * ell
    f = -p.mu_w * N * self.s(v_t)
    Fx = -N * nx + f * tx
    Fy = -N * ny + f * ty
    tau = ell * f - p.eps * (cth * Fy - sth * Fx)
    return [Contact("wall", -1, delta, ddot, N, v_t, f, Fx, Fy, tau, p.k_w)]


def run_ref(case, rtol, zeta, vreg, eps=1e-3, lever="Rd-delta"):
    q0, t_end, k1, c1 = CASES[case]
    p = Params(k1=k1, c1=c1, zeta_w=zeta, mu_w=0.56, pin_angles=[], pin_protrusions=[], v_reg=vreg,
               eps=eps)
    pl = ReferencePlant(p)
    if lever == "Rd":  # variant: wall lever l = R_d (seed eq. 65) for slip and moment
        pl.contacts = _contacts_lever_Rd.__get__(pl)
    scale = rtol / 1e-8
    atol = tuple(a * scale for a in ATOL_DEFAULT)
    res = pl.simulate(list(q0), t_end, dt_out=DT, rtol=rtol, atol=atol)
    # keep only grid points (segment ends are also stored)
    t = res.t
    grid = np.round(t / DT)
    keep = np.abs(t - grid * DT) < 1e-12
    _, ui = np.unique(grid[keep], return_index=True)
    sel = np.flatnonzero(keep)[ui]
    Y = res.y[:, sel]
    onsets = np.array([e[0] for e in res.events if e[1] == "wall" and e[3] == "onset"])
    releases = np.array([e[0] for e in res.events if e[1] == "wall" and e[3] == "release"])
    return dict(t=t[sel], x=Y[0], y=Y[1], theta=Y[2], vx=Y[3], vy=Y[4], omega=Y[5],
                onsets=onsets, releases=releases, nfev=res.nfev, cpu=res.cpu_time)


def run_fmu(case, rtol, zeta, vreg, eps=1e-3, lever="Rd-delta"):
    if lever != "Rd-delta":
        raise SystemExit("the FMU has no lever option")
    import fmpy
    q0, t_end, k1, c1 = CASES[case]
    atol = 1e-11 * rtol / 1e-8
    sv = {"k1": k1, "c1": c1, "wall.zeta": zeta, "wall.mu": 0.56, "pin.count": 0, "v_reg": vreg,
          "x0": q0[0], "y0": q0[1], "theta0": q0[2], "vx0": q0[3], "vy0": q0[4], "omega0": q0[5],
          "rtol": rtol, "atol": atol, "eps": eps}
    c0 = time.process_time()
    res = fmpy.simulate_fmu(FMU, start_values=sv, stop_time=t_end, output_interval=DT,
                            output=["x", "y", "vx", "vy", "r", "theta", "omega", "wall.contact",
                                    "wall.force", "impacts.wall"])
    cpu = time.process_time() - c0
    return dict(t=res["time"], x=res["x"], y=res["y"], theta=res["theta"], vx=res["vx"],
                vy=res["vy"], omega=res["omega"], contact=res["wall.contact"].astype(float),
                force=res["wall.force"], impacts=res["impacts.wall"].astype(float), cpu=cpu)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", required=True, choices=list(CASES))
    ap.add_argument("--side", required=True, choices=["ref", "fmu"])
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--zeta", type=float, default=0.0)
    ap.add_argument("--vreg", type=float, default=1e-3)
    ap.add_argument("--eps", type=float, default=1e-3)
    ap.add_argument("--lever", default="Rd-delta", choices=["Rd-delta", "Rd"])
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    d = (run_ref if a.side == "ref" else run_fmu)(a.case, a.rtol, a.zeta, a.vreg, a.eps, a.lever)
    tag = f"{a.case}_{a.side}_rtol{a.rtol:g}_z{a.zeta:g}" + ("" if a.vreg == 1e-3 else f"_v{a.vreg:g}") + \
        ("" if a.eps == 1e-3 else f"_eps{a.eps:g}") + ("" if a.lever == "Rd-delta" else "_leverRd")
    np.savez(os.path.join(a.out, tag + ".npz"), **d)
    print(tag, "cpu", d["cpu"], "nfev", d.get("nfev"))
