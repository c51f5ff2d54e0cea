"""FMU-only sensitivity of the S8 whirl ratio to the free modelling choices (v_reg, c1, zeta_w,
k_w, I, window/metric). /tmp/venv/bin/python benches/compare/whirl/variants_fmu.py"""
import math, os, sys
import numpy as np
import fmpy
HERE = os.path.dirname(os.path.abspath(__file__))
FMU = os.path.normpath(os.path.join(HERE, "..", "..", "..", "target", "fmu", "rotor.fmu"))
R0 = 0.005

def run(t_end=2.0, dt=1e-4, **kw):
    sv = {"c1": 0.012, "wall.zeta": 0.0, "wall.mu": 0.56, "pin.count": 0, "v_reg": 1e-3,
          "x0": 0.0, "y0": 0.9 * R0, "theta0": 0.0, "vx0": -0.1, "vy0": 0.0,
          "omega0": 2 * math.pi * 3.2, "rtol": 1e-8, "atol": 1e-11}
    sv.update(kw)
    return fmpy.simulate_fmu(FMU, start_values=sv, stop_time=t_end, output_interval=dt,
                             output=["x", "y", "vx", "vy", "omega", "wall.contact", "impacts.wall"])

def ratio(res, t0=1.5, t1=2.0):
    t = res["time"]; w = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    x, y, om = res["x"][w], res["y"][w], res["omega"][w]
    phi = np.unwrap(np.arctan2(y, x))
    r = np.hypot(x, y)
    imp = res["impacts.wall"][w]
    return ((phi[-1] - phi[0]) / (t[w][-1] - t[w][0]) / om.mean(), r.mean() / R0,
            res["wall.contact"][w].mean(), (imp[-1] - imp[0]) / (t1 - t0))

if __name__ == "__main__":
    variants = [("baseline", {}), ("v_reg=1e-2", {"v_reg": 1e-2}), ("v_reg=1e-4", {"v_reg": 1e-4}),
                ("c1=0", {"c1": 0.0}), ("zeta=1e-3", {"wall.zeta": 1e-3}),
                ("zeta=1e-2", {"wall.zeta": 1e-2}), ("k_w=1e7", {"wall.k": 1e7}),
                ("k_w=1e9", {"wall.k": 1e9}), ("eps=0", {"eps": 0.0})]
    print(f"{'variant':14s} {'plain':>9s} {'r/r0':>7s} {'cfrac':>6s} {'imp/s':>6s}   window 1.0-1.5 / 2.0-2.5 / 2.5-3.0")
    for name, kw in variants:
        res = run(t_end=3.0, **kw)
        a = ratio(res)
        others = [ratio(res, a0, a0 + 0.5)[0] for a0 in (1.0, 2.0, 2.5)]
        print(f"{name:14s} {a[0]:9.4f} {a[1]:7.4f} {a[2]:6.3f} {a[3]:6.0f}   " + " ".join(f"{o:8.4f}" for o in others))
