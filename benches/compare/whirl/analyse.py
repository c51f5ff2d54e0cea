"""Whirl/spin metrics for the npz files written by run_whirl.py.

  /tmp/venv/bin/python benches/compare/whirl/analyse.py [files...]   (default: all in out/)
Window: S8 1.5-2.0 s, S2 last second (2-3 s).
Definitions of whirl/spin:
  A plain     : [unwrap(phi)(t1) - unwrap(phi)(t0)] / (t1 - t0) / mean(Omega)
  B lsq       : least-squares slope of unwrap(phi)(t) / mean(Omega)
  C mean-inst : time mean of phidot/Omega, phidot = (x vy - y vx)/r^2
  D med-inst  : median of phidot/Omega
  E contact   : mean of phidot/Omega over samples in wall contact (r > r0)
  F r-weight  : mean(r^2 phidot)/mean(r^2)/mean(Omega)   (angular-momentum-like weighting)
  kin         : -(R_d - d)/(r0 + d) with d = mean penetration while in contact
"""
import glob, os, sys
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
R0, RD = 0.005, 0.050


def metrics(f):
    d = np.load(f)
    case = os.path.basename(f).split("_")[0]
    if case == "S8":
        t0, t1 = 1.5, 2.0
    else:
        t0, t1 = 2.0, 3.0
    t = d["t"]
    w = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    t, x, y, vx, vy, om = (d[k][w] for k in ("t", "x", "y", "vx", "vy", "omega"))
    r = np.hypot(x, y)
    phi = np.unwrap(np.arctan2(y, x))
    phid = (x * vy - y * vx) / r**2
    Om = om.mean()
    inc = r > R0
    out = {}
    out["A_plain"] = (phi[-1] - phi[0]) / (t[-1] - t[0]) / Om
    out["B_lsq"] = np.polyfit(t, phi, 1)[0] / Om
    out["C_meaninst"] = np.mean(phid / om)
    out["D_medinst"] = np.median(phid / om)
    out["E_contact"] = np.mean(phid[inc] / om[inc]) if inc.any() else np.nan
    out["F_rweight"] = np.mean(r**2 * phid) / np.mean(r**2) / Om
    dm = (r[inc] - R0).mean() if inc.any() else 0.0
    out["kin"] = -(RD - dm) / (R0 + dm)
    out["r/r0"] = r.mean() / R0
    out["cfrac"] = inc.mean()
    if "contact" in d.files:
        out["cfrac_fmu"] = d["contact"][w].mean()
        imp = d["impacts"][w]
        out["imp/s"] = (imp[-1] - imp[0]) / (t1 - t0)
    else:
        on = d["onsets"]
        out["imp/s"] = np.sum((on > t0) & (on <= t1)) / (t1 - t0)
    out["Omega"] = Om
    out["Om_end"] = om[-1]
    return out


if __name__ == "__main__":
    files = sys.argv[1:] or sorted(glob.glob(os.path.join(HERE, "out", "*.npz")))
    keys = None
    for f in files:
        m = metrics(f)
        if keys is None:
            keys = list(m)
            print(f"{'run':34s} " + " ".join(f"{k:>10s}" for k in keys))
        print(f"{os.path.basename(f)[:-4]:34s} " + " ".join(f"{m.get(k, np.nan):10.4f}" for k in keys))
