"""rotor.fmu under fmpy: the restitution contact law (contact.law = 1) and the running accounts
(issue 14, items 1-3).

Oracles, independent of the FMU: the restitution e each run is given (a head-on impact of the bare
disc must rebound at e times its approach speed); the energy m v^2 / 2 it starts with
(E + dissipated - work_in must keep it); the force law N = K delta^n (1 + D delta_dot) written out
here with D = alpha / v_in, alpha solved here by bisection on phi(alpha) = phi(-e alpha),
phi(u) = u - ln(1 + u) (the exact restitution of the Hunt-Crossley model, Carvalho & Martins
2019); closed forms of an undamped linear impact; and, for the accounts, the same run at 1 ms and
20 ms communication steps.
"""
import math
import sys
import shutil

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

import fmi_ctypes as F
from conftest import fmu_path, loaded

M, RD, RB = 2.46, 0.050, 0.055
R0 = RB - RD
L = 1e-3  # protrusion of the one pin of the pin cases
K_DEFAULT = {"wall": 1e8, "pin": 200e9 * math.pi * (0.375 * 0.0254) ** 2 / 4 / (1.1 * 1.5896213e-3)}
K_HERTZ = {"wall": 3e10, "pin": 1e10}  # N/m^1.5


def phi(u):
    return u - math.log1p(u)


def alpha(e):
    """D v_in for restitution e: phi(b / e) = phi(-b), b = e alpha in (0, 1), by bisection."""
    if e == 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    for _ in range(200):
        b = 0.5 * (lo + hi)
        if phi(b / e) - phi(-b) > 0:
            lo = b
        else:
            hi = b
    return 0.5 * (lo + hi) / e


class Rotor:
    """One extracted rotor.fmu, instances made on demand."""

    def __init__(self):
        self.path = fmu_path("rotor")
        self.md = read_model_description(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.ty = {v.name: v.type for v in self.md.modelVariables}
        self.dir = fmpy.extract(self.path)

    def slave(self, name="impact"):
        s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier="rotor", instanceName=name)
        s.instantiate()
        return s

    def start(self, s, values):
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, v in values.items():
            if self.ty[name] == "Integer":
                s.setInteger([self.vr[name]], [int(v)])
            else:
                s.setReal([self.vr[name]], [float(v)])
        s.exitInitializationMode()

    def get(self, s, names):
        return dict(zip(names, s.getReal([self.vr[n] for n in names])))

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture(scope="module")
def rotor():
    r = Rotor()
    yield r
    r.close()


def head_on(target, e, n, v, lead):
    """Parameters of the bare disc (k1 = c1 = eps = 0, no friction, no spin) moving along +x at v,
    `lead` seconds before it touches the wall or the pin at angle 0."""
    k = (K_DEFAULT if n == 1.0 else K_HERTZ)[target]
    values = {"k1": 0.0, "c1": 0.0, "eps": 0.0, "wall.mu": 0.0, "pin.mu": 0.0, "contact.law": 1,
              f"{target}.e": e, f"{target}.n": n, f"{target}.k": k, "vx0": v}
    if target == "wall":
        values["pin.count"] = 0
        touch = R0
    else:
        values.update({"pin.count": 1, "pin[1].angle": 0.0, "pin[1].protrusion": L})
        touch = R0 - L
    values["x0"] = touch - v * lead
    return values, k, touch


def impact(rotor, s, target, e, n, v):
    """Run one impact (sampled at 1/50 of its duration) past its end: (rebound ratio, max energy
    balance error / E0, smallest sampled force in contact, max deviation from the law / peak,
    impacts)."""
    k = (K_DEFAULT if n == 1.0 else K_HERTZ)[target]
    depth = ((n + 1) * M * v * v / (2 * k)) ** (1 / (n + 1))
    duration = math.pi * depth / v
    values, k, touch = head_on(target, e, n, v, lead=duration)
    s.reset()
    rotor.start(s, values)
    force = "wall.force" if target == "wall" else "pin[1].force"
    names = ["x", "vx", "energy", "dissipated", "work_in", force]
    e0 = 0.5 * M * v * v
    d = alpha(e) / v
    h = duration / 50
    t, balance, fmin, dev, peak = 0.0, 0.0, math.inf, 0.0, 0.0
    for _ in range(int(5 * duration / h)):
        s.doStep(t, h)
        t += h
        o = rotor.get(s, names)
        balance = max(balance, abs(o["energy"] + o["dissipated"] - o["work_in"] - e0) / e0)
        assert o[force] >= 0.0, o
        delta = o["x"] - touch
        if delta > 0:
            law = k * delta ** n * (1 + d * o["vx"])
            if delta > 1e-12:  # the model's own penetration rounds differently next to 0
                fmin = min(fmin, o[force])
            dev = max(dev, abs(o[force] - law))
            peak = max(peak, law)
    assert o["x"] < touch, "the disc must have left the obstacle"
    impacts = s.getInteger([rotor.vr["impacts.wall" if target == "wall" else "impacts.pins"]])[0]
    return -o["vx"] / v, balance, fmin, dev / peak, impacts


@pytest.mark.parametrize("target", ["wall", "pin"])
@pytest.mark.parametrize("n", [1.0, 1.5])
def test_head_on_impacts_rebound_with_the_given_restitution(rotor, target, n):
    """Rebound within 2 % of e for e in {0.3 .. 1} and 0.01 to 1 m/s (to the integrator's error in
    fact); E + D - W = E0; the force follows the law and is never tensile (the clip never acts:
    no sticking at separation); one onset per impact."""
    s = rotor.slave()
    worst = 0.0
    try:
        for e in (0.3, 0.5, 0.7, 0.9, 0.95, 1.0):
            for v in (0.01, 0.1, 1.0):
                ratio, balance, fmin, dev, impacts = impact(rotor, s, target, e, n, v)
                case = f"{target} n {n} e {e} v {v}"
                assert abs(ratio / e - 1) < 0.02, f"{case}: rebound ratio {ratio}"
                assert abs(ratio / e - 1) < 1e-6, f"{case}: rebound ratio {ratio}"
                assert balance < 1e-7, f"{case}: energy balance {balance}"
                assert fmin > 0, f"{case}: force {fmin} in contact"
                assert dev < 1e-9, f"{case}: force law deviation {dev} of the peak"
                assert impacts == 1, f"{case}: {impacts} onsets"
                worst = max(worst, abs(ratio / e - 1))
    finally:
        s.freeInstance()
    print(f"{target} n {n}: worst rebound ratio error {worst:.1e}")


@pytest.mark.parametrize("target", ["wall", "pin"])
@pytest.mark.parametrize("n", [1.0, 1.5])
def test_elastic_restitution_conserves_energy(rotor, target, n):
    """e = 1: no dissipation at all, and E constant to the integrator's tolerance (rtol 1e-8)."""
    s = rotor.slave()
    try:
        values, k, touch = head_on(target, 1.0, n, 0.1, lead=1e-3)
        rotor.start(s, values)
        e0 = 0.5 * M * 0.01
        t = 0.0
        for _ in range(300):
            s.doStep(t, 1e-5)
            t += 1e-5
            o = rotor.get(s, ["energy", "dissipated"])
            assert o["dissipated"] == 0.0
            assert abs(o["energy"] / e0 - 1) < 1e-7, o
    finally:
        s.freeInstance()


def run_accounts(rotor, values, stop, h):
    s = rotor.slave("accounts")
    names = ["wall.contact_time", "pin.contact_time", "r_max", "wall.force_max", "pin.force_max",
             "wall.first_contact"]
    try:
        rotor.start(s, values)
        n = round(stop / h)
        t = 0.0
        for k in range(n):
            t_next = stop if k == n - 1 else t + h
            s.doStep(t, t_next - t)
            t = t_next
        return rotor.get(s, names)
    finally:
        s.freeInstance()


def test_accounts_of_an_elastic_linear_impact_from_closed_forms(rotor):
    """An undamped linear wall impact at 0.1 m/s lasts pi sqrt(m/k), peaks at v sqrt(k m) and at
    r0 + v sqrt(m/k), and begins at 1 ms: read after one 20 ms step (the impact lasts 0.5 ms)."""
    values, k, touch = head_on("wall", 1.0, 1.0, 0.1, lead=1e-3)
    values.update({"contact.law": 0, "rtol": 1e-11, "atol": 1e-14})
    a = run_accounts(rotor, values, 0.02, 0.02)
    assert a["wall.contact_time"] == pytest.approx(math.pi * math.sqrt(M / k), rel=1e-9)
    assert a["wall.force_max"] == pytest.approx(0.1 * math.sqrt(k * M), rel=1e-9)
    assert a["r_max"] == pytest.approx(R0 + 0.1 * math.sqrt(M / k), rel=1e-12)
    assert a["wall.first_contact"] == pytest.approx(1e-3, abs=1e-12)
    assert a["pin.contact_time"] == 0.0 and a["pin.force_max"] == 0.0


T_MIN = 6.757406e-3
SCENARIOS = {
    # S11: four pins at 1.1 L_min, 5 T_min, pin impacts; with the restitution law at pin e = 0.7
    "s11-restitution": ({"contact.law": 1, "pin.e": 0.7, "drive.torque": 5 * T_MIN,
                         **{f"pin[{i}].protrusion": 1.74859e-3 for i in range(1, 5)}}, 3.0),
    # S8: the seed's backward-whirl case, chattering wall contact
    "s8-wall": ({"pin.count": 0, "y0": 0.9 * R0, "vx0": -0.1, "omega0": 2 * math.pi * 3.2}, 1.0),
}


@pytest.mark.parametrize("case", list(SCENARIOS))
def test_accounts_do_not_depend_on_the_communication_step(rotor, case):
    """1 ms and 20 ms steps give the same accounts to 1e-9, at rtol 1e-11: the two step sequences'
    trajectories differ by the integrator's error, which the accounts follow (at the default
    rtol 1e-8 they agree to ~4e-8)."""
    values, stop = SCENARIOS[case]
    values = {**values, "rtol": 1e-11, "atol": 1e-14}
    fine = run_accounts(rotor, values, stop, 1e-3)
    coarse = run_accounts(rotor, values, stop, 2e-2)
    touched = [n for n in fine if n != "wall.first_contact" and fine[n] > 0]
    assert touched, f"{case}: nothing touched"
    for name in fine:
        assert coarse[name] == pytest.approx(fine[name], rel=1e-9, abs=0.0), (case, name, fine, coarse)


@pytest.mark.parametrize("name, value, words", [
    ("wall.e", 0.0, "(0, 1]"), ("pin.e", 1.5, "(0, 1]"), ("wall.n", 0.5, "[1, 3]"),
    ("pin.n", 3.5, "[1, 3]"), ("contact.law", 2, "[0, 1]")])
def test_new_parameters_are_refused_out_of_range_by_name(name, value, words):
    with loaded("rotor") as b:
        i = b.instance("range")
        v = b.by_name[name]
        st = i.set(v.type, [v.valueReference], [value])
        assert st == F.ERROR
        msg = i.last_message()
        assert name in msg and words in msg, msg
        i.free()


def test_the_xml_minimum_of_restitution_is_accepted_and_below_it_refused():
    """e > 0 is written min = the smallest normal double (the XML has no open bounds): that value
    and 1e-6 run, 0 and the subnormals below it are refused, naming the variable."""
    with loaded("rotor") as b:
        assert float(b.by_name["wall.e"].min) == sys.float_info.min
        assert float(b.by_name["pin.e"].min) == sys.float_info.min
        for e in (1e-6, sys.float_info.min):
            i = b.instance("range")
            i.init({"contact.law": 1, "pin.e": e})
            assert b.ExitInitializationMode(i.c) == F.OK, i.log
            i.free()
        for e in (0.0, np.nextafter(0.0, 1.0), np.nextafter(sys.float_info.min, 0.0)):
            i = b.instance("range")
            st = i.set("Real", [b.by_name["wall.e"].valueReference], [e])
            assert st == F.ERROR and "wall.e" in i.last_message() and "(0, 1]" in i.last_message()
            i.free()
