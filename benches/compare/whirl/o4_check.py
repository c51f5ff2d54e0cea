"""Oracle O4 (static wall-contact calls) on both plants.
Reference: ReferencePlant.contacts(q) directly. FMU: one tiny doStep (h = 1e-9 s) from the state
with k1 = c1 = 0, T = 0; the contact force / moment are recovered from the accelerations
(theta = 0: tau = I dOmega/dt, Fx = m (ax - eps Om^2), Fy = m (ay + eps thdd)); O(h) accurate.
  /tmp/venv/bin/python benches/compare/whirl/o4_check.py"""
import math, os, shutil, sys, tempfile
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from reference_plant import Params, ReferencePlant
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
FMU = os.path.normpath(os.path.join(HERE, "..", "..", "..", "target", "fmu", "rotor.fmu"))
r0 = 0.005; ell = 0.05 - 1e-6
cases = [  # name, q, expected (Fx, Fy, tau)
    ("+x, v=0, Om=0", (r0 + 1e-6, 0, 0, 0, 0, 0), (-100, 0, 0)),
    ("+x, Om=+10", (r0 + 1e-6, 0, 0, 0, 0, 10), (-100, -55.9999, -2.74394)),
    ("+y, Om=+10", (0, r0 + 1e-6, 0, 0, 0, 10), (55.9999, -100, -2.69994)),
    ("+x rolling vy=0.1, Om=-0.1/l", (r0 + 1e-6, 0, 0, 0, 0.1, -0.1 / ell), (-100, 0, None)),
]
p = Params(k1=0.0, c1=0.0, pin_angles=[], pin_protrusions=[])
pl = ReferencePlant(p)
md = read_model_description(FMU); vr = {v.name: v.valueReference for v in md.modelVariables}
d = extract(FMU)
h = 1e-9
print(f"{'case':30s} {'ref Fx':>10s} {'ref Fy':>10s} {'ref tau':>10s} | {'fmu Fx':>10s} {'fmu Fy':>10s} {'fmu tau':>10s} | expected")
for name, q, exp in cases:
    c = pl.contacts(q)[0]
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="o4")
    f.instantiate(); f.setupExperiment(startTime=0.0)
    f.setInteger([vr["pin.count"]], [0])
    sv = {"k1": 0.0, "c1": 0.0, "x0": q[0], "y0": q[1], "theta0": q[2],
          "vx0": q[3], "vy0": q[4], "omega0": q[5], "rtol": 1e-12, "atol": 1e-15}
    f.setReal([vr[k] for k in sv], list(sv.values()))
    f.enterInitializationMode(); f.exitInitializationMode()
    f.doStep(0.0, h)
    vx, vy, om, th = f.getReal([vr["vx"], vr["vy"], vr["omega"], vr["theta"]])
    f.terminate(); f.freeInstance()
    ax, ay, thdd = (vx - q[3]) / h, (vy - q[4]) / h, (om - q[5]) / h
    Om = q[5]
    tau = p.I * thdd
    Fx = p.m * (ax - p.eps * Om**2)
    Fy = p.m * (ay + p.eps * thdd)
    print(f"{name:30s} {c.Fx:10.5f} {c.Fy:10.5f} {c.tau:10.6f} | {Fx:10.5f} {Fy:10.5f} {tau:10.6f} | {exp}")
shutil.rmtree(d, ignore_errors=True)
