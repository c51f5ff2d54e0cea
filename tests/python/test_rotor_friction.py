"""rotor.fmu under fmpy: Coulomb friction with stick (friction.law = 1).

Oracles, independent of the FMU: a balanced shaftless disc pressed onto the wall and pushed along
it rolls with a = P / (m (1 + kappa)) and a friction force -P kappa / (1 + kappa), kappa = I / (m
lever^2), while that force is within mu N; above it, it slips with a = (P - mu N) / m and
omega' = -mu N lever / I. After the 20 s run-up from rest without pins it rolls in backward whirl
at -(R_d - delta) / (r0 + delta) of the spin (O7) with the friction inside its cone.
"""
import math

import pytest

import fmi_ctypes as F
from conftest import loaded
from test_rotor_impact import Rotor

M, RD, RB, KW, MU = 2.46, 0.050, 0.055, 1e8, 0.56
R0 = RB - RD
PRESS = 1000.0  # outward load pressing the disc onto the wall at +x, N
T_MIN = 6.757406e-3  # the FMU's T_min (docs/model.md), to 7 digits: it only sets the torque


@pytest.fixture(scope="module")
def rotor():
    r = Rotor()
    yield r
    r.close()


def pushed(rotor, s, push, t_end=5e-5, steps=4):
    """The disc on the wall under PRESS and the push along +y: outputs after t_end."""
    s.reset()
    rotor.start(s, {"k1": 0.0, "c1": 0.0, "eps": 0.0, "pin.count": 0, "friction.law": 1,
                    "x0": R0 + PRESS / KW, "load.fx": PRESS, "load.fy": push})
    h = t_end / steps
    for k in range(steps):
        s.doStep(k * h, h)
    return rotor.get(s, ["vy", "omega", "wall.force", "wall.friction", "dissipated"])


def test_a_pushed_disc_rolls_below_the_friction_limit_and_slips_above_it(rotor):
    lever = RD - PRESS / KW
    kappa = (M * RD * RD / 2) / (M * lever * lever)
    mu_n = MU * PRESS
    limit = mu_n * (1 + kappa) / kappa
    t = 5e-5
    s = rotor.slave("pushed")
    try:
        for scale in (0.5, 0.99):
            o = pushed(rotor, s, scale * limit)
            a = scale * limit / (M * (1 + kappa))
            assert o["vy"] == pytest.approx(a * t, rel=1e-4), (scale, o)
            assert o["omega"] * lever == pytest.approx(-o["vy"], rel=1e-6), o
            assert o["wall.friction"] == pytest.approx(-scale * limit * kappa / (1 + kappa), rel=1e-4), o
            assert o["wall.force"] == pytest.approx(PRESS, rel=1e-4), o
        for scale in (1.1, 2.0):
            o = pushed(rotor, s, scale * limit)
            assert o["vy"] == pytest.approx((scale * limit - mu_n) / M * t, rel=1e-4), (scale, o)
            assert o["omega"] == pytest.approx(-mu_n * lever / (M * RD * RD / 2) * t, rel=1e-4), o
            assert o["wall.friction"] == pytest.approx(-mu_n, rel=1e-4), o
            assert o["dissipated"] > 0.0
    finally:
        s.terminate()
        s.freeInstance()


def test_the_run_up_ends_rolling_in_backward_whirl_within_the_cone(rotor):
    s = rotor.slave("runup")
    try:
        s.reset()
        rotor.start(s, {"pin.count": 0, "friction.law": 1, "drive.torque": 5 * T_MIN})
        names = ["x", "y", "vx", "vy", "omega", "wall.force", "wall.friction"]
        t, h = 0.0, 1e-3
        worst = 0.0
        for _ in range(20_000):
            s.doStep(t, h)
            t += h
            o = rotor.get(s, ["wall.force", "wall.friction"])
            worst = max(worst, abs(o["wall.friction"]) - MU * o["wall.force"] * (1 + 1e-9))
        assert worst <= 1e-9, f"friction beyond its cone by {worst} N"
        o = rotor.get(s, names)
        r = math.hypot(o["x"], o["y"])
        whirl = (o["x"] * o["vy"] - o["y"] * o["vx"]) / (r * r)
        delta = r - R0
        assert whirl / o["omega"] == pytest.approx(-(RD - delta) / (R0 + delta), rel=1e-3), o
    finally:
        s.terminate()
        s.freeInstance()


def test_an_unknown_friction_law_is_refused_by_name():
    with loaded("rotor") as b:
        i = b.instance("range")
        v = b.by_name["friction.law"]
        assert i.set(v.type, [v.valueReference], [2]) == F.ERROR
        msg = i.last_message()
        assert "friction.law" in msg and "[0, 1]" in msg, msg
        i.free()
