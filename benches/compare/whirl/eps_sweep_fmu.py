"""S8 whirl ratio vs unbalance eps and theta0 (FMU only).  /tmp/venv/bin/python benches/compare/whirl/eps_sweep_fmu.py"""
import math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from variants_fmu import run, ratio
RD, R0 = 0.05, 0.005
print(f"{'eps':>8s} {'theta0':>7s} {'plain':>9s} {'r/r0':>7s} {'cfrac':>6s} {'imp/s':>6s} {'-R_d/rbar':>10s}")
for eps, th0 in [(0, 0), (1e-5, 0), (1e-4, 0), (2.5e-4, 0), (5e-4, 0), (1e-3, 0), (1e-3, math.pi / 2), (1e-3, math.pi)]:
    a = ratio(run(eps=eps, theta0=th0))
    print(f"{eps:8.1e} {th0:7.3f} {a[0]:9.4f} {a[1]:7.4f} {a[2]:6.3f} {a[3]:6.0f} {-RD / (a[1] * R0):10.4f}")
