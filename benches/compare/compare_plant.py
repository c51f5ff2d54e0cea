"""Our rotor plant (rotor.fmu) against the independent SciPy reference plant (issue 8, item 2).

Runs the run-up at 5 T_min from rest with four pins at 1.1 L_min and without pins, in
  (a) the SciPy reference (reference_plant.py: solve_ivp DOP853, segmented at contact events) and
  (b) rotor.fmu, once through fmpy.simulate_fmu and once through a bare fmpy FMU2Slave doStep loop,
at equal tolerance (rtol 1e-8, atol 1e-11 m scaled per state as in docs/model.md, integrator), with a
1 ms output grid on both sides, and prints the agreement of the outcomes and the wall-time ratios,
all measured side by side in this one run.

Full run (4 s, both cases; the no-pin reference run can take minutes):
    /tmp/venv/bin/python benches/compare/compare_plant.py
Quick run (2 s horizon, first contacts only):
    /tmp/venv/bin/python benches/compare/compare_plant.py --quick
Options: --t-end S, --cases pins,nopins, --fmu PATH, --repeat N (FMU timing repetitions).

The FMU timings include fmpy's per-step Python overhead (one doStep + getReal per 1 ms output
step, 4000 steps for 4 s); the bare-loop figure minimises it. The native cost of the plant (no
Python) is measured by the Rust benches, not here.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from reference_plant import (  # noqa: E402
    ATOL_DEFAULT,
    K_PIN_DEFAULT,
    L_PIN_DEFAULT,
    RTOL_DEFAULT,
    T_MIN,
    Params,
    ReferencePlant,
)

DEFAULT_FMU = os.path.normpath(os.path.join(HERE, "..", "..", "target", "fmu", "rotor.fmu"))
TORQUE = 5 * T_MIN  # 0.03378703 N m
DT_OUT = 1e-3
OUTPUTS = [
    "x", "y", "r", "theta", "omega", "wall.contact", "wall.force", "impacts.wall", "impacts.pins",
    "energy", "dissipated", "work_in", "angular_momentum",
] + [f"pin[{i}].force" for i in range(1, 5)]


# ------------------------------------------------------------------------------ FMU side
def fmu_start_values(n_pins):
    sv = {
        "drive.mode": 0,
        "drive.torque": TORQUE,
        "pin.count": n_pins,
        "rtol": RTOL_DEFAULT,
        "atol": ATOL_DEFAULT[0],
    }
    for i in range(1, n_pins + 1):
        sv[f"pin[{i}].protrusion"] = L_PIN_DEFAULT
    return sv


def check_fmu_defaults(path):
    """Compare the FMU's parameter start values with the reference defaults."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    start = {}
    for sv in root.iter("ScalarVariable"):
        for child in sv:
            if "start" in child.attrib:
                start[sv.attrib["name"]] = float(child.attrib["start"])
    p = Params()
    expect = {
        "m": p.m, "R_d": p.R_d, "R_b": p.R_b, "eps": p.eps, "k1": p.k1, "c1": p.c1, "I": p.I,
        "wall.k": p.k_w, "wall.zeta": p.zeta_w, "wall.mu": p.mu_w, "pin.k": K_PIN_DEFAULT,
        "pin.zeta": p.zeta_p, "pin.mu": p.mu_p, "v_reg": p.v_reg,
        "pin[1].angle": 0.0, "pin[2].angle": 0.5 * math.pi, "pin[3].angle": math.pi,
        "pin[4].angle": 1.5 * math.pi, "rtol": RTOL_DEFAULT, "atol": ATOL_DEFAULT[0],
    }
    bad = []
    for k, v in expect.items():
        if k not in start:
            bad.append(f"{k}: missing in the FMU")
        elif not math.isclose(start[k], v, rel_tol=1e-9, abs_tol=1e-15):
            bad.append(f"{k}: FMU {start[k]!r} vs reference {v!r}")
    return bad


def run_fmu_simulate(path, n_pins, t_end):
    import fmpy

    t0 = time.perf_counter()
    res = fmpy.simulate_fmu(
        path,
        start_values=fmu_start_values(n_pins),
        stop_time=t_end,
        output_interval=DT_OUT,
        output=OUTPUTS,
    )
    return res, time.perf_counter() - t0


def run_fmu_bare(unzipdir, md, n_pins, t_end, dt_comm=DT_OUT, rtol=RTOL_DEFAULT,
                 atol=ATOL_DEFAULT[0]):
    """Bare FMU2Slave loop: one doStep and one getReal of (x, y, omega) per dt_comm.

    Returns (rec, wall, cpu, extra): rec has shape (n + 1, 3); the timing covers instantiate ..
    last doStep. dt_comm = t_end gives a single doStep over the whole run: the plant's own cost
    with practically no fmpy overhead.
    """
    from fmpy.fmi2 import FMU2Slave

    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="rotor",
    )
    t_wall0 = time.perf_counter()
    t_cpu0 = time.process_time()
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=t_end)
    fmu.enterInitializationMode()
    sv = fmu_start_values(n_pins)
    sv["rtol"], sv["atol"] = rtol, atol
    for k, v in sv.items():
        if k in ("drive.mode", "pin.count"):
            fmu.setInteger([vr[k]], [int(v)])
        else:
            fmu.setReal([vr[k]], [float(v)])
    fmu.exitInitializationMode()
    n = int(round(t_end / dt_comm))
    out_vr = [vr["x"], vr["y"], vr["omega"]]
    rec = np.empty((n + 1, 3))
    rec[0] = fmu.getReal(out_vr)
    for k in range(n):
        fmu.doStep(currentCommunicationPoint=k * dt_comm, communicationStepSize=dt_comm)
        rec[k + 1] = fmu.getReal(out_vr)
    wall = time.perf_counter() - t_wall0
    cpu = time.process_time() - t_cpu0
    extra = dict(zip(("impacts.wall", "impacts.pins"),
                     fmu.getInteger([vr["impacts.wall"], vr["impacts.pins"]])))
    fmu.terminate()
    fmu.freeInstance()
    return rec, wall, cpu, extra


def fmpy_call_overhead(unzipdir, md, n=4000):
    """Wall time of n getReal calls of 3 variables through fmpy (the per-call Python cost)."""
    from fmpy.fmi2 import FMU2Slave

    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ovh")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    out_vr = [vr["x"], vr["y"], vr["omega"]]
    t0 = time.perf_counter()
    for _ in range(n):
        fmu.getReal(out_vr)
    w = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return w


# ------------------------------------------------------------------------------ reference side
def run_reference(n_pins, t_end, rtol=RTOL_DEFAULT, atol=ATOL_DEFAULT):
    if n_pins == 4:
        p = Params(torque=TORQUE)
    else:
        p = Params(torque=TORQUE, pin_angles=[], pin_protrusions=[])
    pl = ReferencePlant(p)
    return pl.simulate([0.0] * 6, t_end, dt_out=DT_OUT, rtol=rtol, atol=atol)


# ------------------------------------------------------------------------------ comparison
def first_time_above(t, v, thr):
    i = np.nonzero(v > thr)[0]
    return float(t[i[0]]) if i.size else None


def fmt_t(v):
    return "never" if v is None else f"{v:.3f} s"


def traj_diff(t, A, B):
    """A, B: (x, y, omega) arrays on the same grid -> (dr, dOmega) arrays."""
    n = min(len(A[0]), len(B[0]), len(t))
    dr = np.hypot(np.asarray(A[0][:n]) - B[0][:n], np.asarray(A[1][:n]) - B[1][:n])
    do = np.abs(np.asarray(A[2][:n]) - B[2][:n])
    return dr, do


def diff_line(label, t, A, B):
    dr, do = traj_diff(t, A, B)
    tt = t[: dr.size]
    return (f"  {label:30s} max|dr_B| {dr.max()*1e3:9.3e} mm, max|dOmega| {do.max():9.3e} rad/s, "
            f"|dOmega(end)| {do[-1]:9.3e}; |dr_B|>1um from {fmt_t(first_time_above(tt, dr, 1e-6))}, "
            f"|dOmega|>1e-3 from {fmt_t(first_time_above(tt, do, 1e-3))}")


def best_of(repeat, fn):
    best = None
    for _ in range(repeat):
        out = fn()
        if best is None or out[1] < best[1]:
            best = out
    return best


def compare_case(name, n_pins, t_end, fmu_path, unzipdir, md, repeat, tight):
    print(f"\n=== {name}: 5 T_min = {TORQUE:.8f} N m from rest, {t_end:g} s, pin.count {n_pins} ===")
    # FMU first (fast); repeat and keep the best time
    def sim():
        c0 = time.process_time()
        r_, w_ = run_fmu_simulate(fmu_path, n_pins, t_end)
        return r_, w_, time.process_time() - c0

    fres, f_wall, f_cpu = best_of(repeat, sim)
    rec, b_wall, b_cpu, _ = best_of(repeat, lambda: run_fmu_bare(unzipdir, md, n_pins, t_end))
    one, o_wall, o_cpu, o_extra = best_of(
        repeat, lambda: run_fmu_bare(unzipdir, md, n_pins, t_end, dt_comm=t_end))
    print(f"  FMU, fmpy.simulate_fmu, 1 ms steps : wall {f_wall:8.4f} s  cpu {f_cpu:8.4f} s  (best of {repeat})")
    print(f"  FMU, bare FMU2Slave loop, 1 ms     : wall {b_wall:8.4f} s  cpu {b_cpu:8.4f} s")
    print(f"  FMU, one doStep over {t_end:g} s        : wall {o_wall:8.4f} s  cpu {o_cpu:8.4f} s  "
          "(plant cost, ~no fmpy overhead)")
    sys.stdout.flush()
    ref = run_reference(n_pins, t_end)
    print(f"  reference (SciPy DOP853)           : wall {ref.wall_time:8.4f} s  cpu {ref.cpu_time:8.4f} s"
          f"  nfev {ref.nfev}, {ref.n_segments} segments, {ref.cpu_time / max(ref.nfev, 1) * 1e6:.1f} "
          "us cpu per RHS (incl. solver/event overhead)")

    # align the grids
    ft = fres["time"]
    n = min(ft.size, ref.t.size)
    if not np.allclose(ft[:n], ref.t[:n], atol=1e-9):
        print("  WARNING: output grids differ")
    rt = ref.t[:n]
    ry = ref.y[:, :n]
    fx, fy, fom = fres["x"][:n], fres["y"][:n], fres["omega"][:n]

    E_ref = ref.energy()[:n]
    W_ref = TORQUE * ry[2]  # work of a constant torque from theta = 0
    D_ref = W_ref - (E_ref - E_ref[0])
    L_ref = ref.angular_momentum()[:n]
    r_ref = np.hypot(ry[0], ry[1])

    rows = [
        ("max r on the 1 ms grid [mm]", f"{r_ref.max()*1e3:.6f}", f"{fres['r'][:n].max()*1e3:.6f}"),
        ("max r, located exactly [mm]", f"{ref.max_r()*1e3:.6f}", "-"),
        ("wall contact", "yes" if ref.impacts("wall") else "no",
         "yes" if (fres["wall.contact"].max() > 0 or fres["impacts.wall"][-1] > 0) else "no"),
        ("wall impacts", f"{ref.impacts('wall')}", f"{int(fres['impacts.wall'][-1])}"),
        ("pin impacts", f"{ref.impacts('pin')}", f"{int(fres['impacts.pins'][-1])}"),
        (f"Omega({t_end:g} s) [rad/s]", f"{ry[5, -1]:.6f}", f"{fom[-1]:.6f}"),
        (f"Omega({t_end:g} s), one doStep [rad/s]", "-", f"{one[-1, 2]:.6f}"),
        (f"Omega/omega_n at {t_end:g} s", f"{ry[5, -1]/math.sqrt(482.54/2.46):.5f}",
         f"{fom[-1]/math.sqrt(482.54/2.46):.5f}"),
        ("max Omega [rad/s]", f"{ry[5].max():.6f}", f"{fom.max():.6f}"),
        (f"energy({t_end:g} s) [J]", f"{E_ref[-1]:.8f}", f"{fres['energy'][n-1]:.8f}"),
        (f"work_in({t_end:g} s) [J]", f"{W_ref[-1]:.8f}", f"{fres['work_in'][n-1]:.8f}"),
        (f"dissipated({t_end:g} s) [J]", f"{D_ref[-1]:.8f}", f"{fres['dissipated'][n-1]:.8f}"),
        (f"L_O({t_end:g} s) [kg m2/s]", f"{L_ref[-1]:.8f}", f"{fres['angular_momentum'][n-1]:.8f}"),
    ]
    print(f"  {'quantity':38s} {'reference':>14s} {'rotor.fmu':>14s}")
    for q, a, b in rows:
        print(f"  {q:38s} {a:>14s} {b:>14s}")
    print(f"  FMU energy balance: max |work_in - dissipated - (E - E0)| = "
          f"{np.max(np.abs(fres['work_in'] - fres['dissipated'] - (fres['energy'] - fres['energy'][0]))):.3e} J")
    print(f"  max |E(ref) - E(fmu)| over time: {np.max(np.abs(E_ref - fres['energy'][:n])):.3e} J")
    R = (ry[0], ry[1], ry[5])
    F = (fx, fy, fom)
    print(diff_line("reference vs FMU:", rt, R, F))
    print(diff_line("FMU bare loop vs simulate_fmu:", rt, (rec[:, 0], rec[:, 1], rec[:, 2]), F))
    if ref.events:
        first = [e for e in ref.events if e[3] == "onset"][:3]
        print("  reference first onsets: " + ", ".join(
            f"{e[1]}{e[2]+1 if e[1]=='pin' else ''} {e[0]:.6f} s" for e in first))
    if tight:
        rt2, asc = 1e-10, 1e-2
        print(f"  convergence: both sides again at rtol {rt2:g}, atol x {asc:g}")
        ref2 = run_reference(n_pins, t_end, rtol=rt2, atol=tuple(a * asc for a in ATOL_DEFAULT))
        rec2, w2, c2, _ = run_fmu_bare(unzipdir, md, n_pins, t_end, rtol=rt2, atol=ATOL_DEFAULT[0] * asc)
        print(f"    reference tight: cpu {ref2.cpu_time:.2f} s, nfev {ref2.nfev}, impacts wall "
              f"{ref2.impacts('wall')} pins {ref2.impacts('pin')}, Omega(end) {ref2.y[5, -1]:.6f}; "
              f"FMU tight: cpu {c2:.3f} s, Omega(end) {rec2[-1, 2]:.6f}")
        R2 = (ref2.y[0], ref2.y[1], ref2.y[5])
        F2 = (rec2[:, 0], rec2[:, 1], rec2[:, 2])
        print(diff_line("reference: default vs tight", rt, R, R2))
        print(diff_line("FMU: default vs tight", rt, F, F2))
        print(diff_line("tight reference vs tight FMU", rt, R2, F2))
    print(f"  cpu-time ratio reference / FMU(simulate_fmu, 1 ms) : {ref.cpu_time / f_cpu:8.1f}")
    print(f"  cpu-time ratio reference / FMU(bare loop, 1 ms)    : {ref.cpu_time / b_cpu:8.1f}")
    print(f"  cpu-time ratio reference / FMU(one doStep)         : {ref.cpu_time / o_cpu:8.1f}")
    return dict(ref_wall=ref.wall_time, ref_cpu=ref.cpu_time, fmu_wall=f_wall, fmu_cpu=f_cpu,
                bare_wall=b_wall, bare_cpu=b_cpu, one_wall=o_wall, one_cpu=o_cpu, nfev=ref.nfev)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="2 s horizon instead of 4 s (covers the first pin and wall contacts)")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--cases", default="pins,nopins")
    ap.add_argument("--fmu", default=DEFAULT_FMU)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tight", action="store_true",
                    help="also run both sides at rtol 1e-10, atol/100 (convergence check; slow)")
    a = ap.parse_args()
    t_end = a.t_end if a.t_end is not None else (2.0 if a.quick else 4.0)
    if not os.path.exists(a.fmu):
        sys.exit(f"{a.fmu} not found: build it with `cargo xtask pack`")

    import fmpy
    import scipy

    print("compare_plant: rotor.fmu vs SciPy reference plant (PHYSICS.md section 1)")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, SciPy {scipy.__version__}, NumPy {np.__version__}, "
          f"FMPy {fmpy.__version__}")
    print(f"FMU: {a.fmu}")
    print(f"tolerances: rtol {RTOL_DEFAULT:g}, atol {ATOL_DEFAULT} (FMU: atol {ATOL_DEFAULT[0]:g} "
          "scaled by (1, 1, 1e3, 10, 10, 1e3))")
    bad = check_fmu_defaults(a.fmu)
    print("FMU parameter defaults vs reference: " + ("all equal" if not bad else "; ".join(bad)))

    md = fmpy.read_model_description(a.fmu)
    unzipdir = tempfile.mkdtemp(prefix="rotor_fmu_")
    try:
        fmpy.extract(a.fmu, unzipdir)
        summary = {}
        for case in a.cases.split(","):
            if case == "pins":
                summary[case] = compare_case("four pins at 1.1 L_min", 4, t_end, a.fmu, unzipdir, md,
                                             a.repeat, a.tight)
            elif case == "nopins":
                summary[case] = compare_case("no pins", 0, t_end, a.fmu, unzipdir, md, a.repeat, a.tight)
            else:
                sys.exit(f"unknown case {case}")
            sys.stdout.flush()
        ovh = fmpy_call_overhead(unzipdir, md)
        print(f"\nfmpy overhead: 4000 getReal calls take {ovh*1e3:.1f} ms "
              f"({ovh/4000*1e6:.1f} us per call; a 1 ms-step run makes 4000 doStep + 4000 getReal)")
        print("\n=== time summary (cpu s; wall s in brackets; the 2 cores may be shared) ===")
        for k, s in summary.items():
            print(f"  {k:7s} reference {s['ref_cpu']:8.3f} ({s['ref_wall']:.3f}) | "
                  f"FMU simulate_fmu {s['fmu_cpu']:7.4f} ({s['fmu_wall']:.4f}) ratio {s['ref_cpu']/s['fmu_cpu']:6.1f} | "
                  f"bare loop {s['bare_cpu']:7.4f} ratio {s['ref_cpu']/s['bare_cpu']:6.1f} | "
                  f"one doStep {s['one_cpu']:7.4f} ratio {s['ref_cpu']/s['one_cpu']:6.1f}")
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


if __name__ == "__main__":
    main()
