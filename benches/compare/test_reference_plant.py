"""Self-checks of the SciPy reference plant against the closed-form oracles of docs/model.md (oracles).

Run: /tmp/venv/bin/python -m pytest benches/compare/test_reference_plant.py -q   (a few seconds)
"""

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from reference_plant import ATOL_DEFAULT, K_PIN_DEFAULT, Params, ReferencePlant, l_min  # noqa: E402


def test_defaults_match_physics_md():
    p = Params()
    assert p.I == pytest.approx(3.075e-3, rel=1e-12)
    assert l_min(4) == pytest.approx(1.58962e-3, abs=1e-8)
    assert 1.1 * l_min(4) == pytest.approx(1.74859e-3, abs=1e-8)
    assert K_PIN_DEFAULT == pytest.approx(8.1501e9, rel=1e-4)


# ---------------------------------------------------------------- O2
def test_o2_energy_and_angular_momentum_conserved():
    p = Params(c1=0.0, wall=False, pin_angles=[], pin_protrusions=[])
    pl = ReferencePlant(p)
    q0 = [1e-3, 0.0, 0.0, 0.0, 0.01, 2 * math.pi * 4]
    assert pl.energy(q0) == pytest.approx(0.972928544, rel=1e-9)
    assert pl.angular_momentum(q0) == pytest.approx(7.745603237e-2, rel=1e-9)
    # rtol 1e-8 gives a drift of 8e-10 (DOP853 truncation error); 1e-10 gives 2e-10
    res = pl.simulate(q0, 10.0, dt_out=1e-2, rtol=1e-10)
    E = res.energy()
    L = res.angular_momentum()
    assert np.max(np.abs(E / E[0] - 1)) < 1e-9
    assert np.max(np.abs(L / L[0] - 1)) < 1e-9
    assert not res.events


# ---------------------------------------------------------------- O3, O3b
def test_o3_centred_balanced_rotor_spins_up_exactly():
    p = Params(eps=0.0, torque=0.01)
    res = ReferencePlant(p).simulate([0.0] * 6, 5.0, dt_out=0.1)
    assert np.all(res.y[0] == 0.0) and np.all(res.y[1] == 0.0)
    assert res.y[5, -1] == pytest.approx(16.260162601626, rel=1e-10)


def test_o3b_unbalanced_rotor_at_rest_stays_at_rest():
    res = ReferencePlant(Params()).simulate([0.0] * 6, 2.0, dt_out=0.1)
    assert np.all(res.y == 0.0)


# ---------------------------------------------------------------- O4 (static contact calls)
def _one(pl, q):
    cs = pl.contacts(q)
    assert len(cs) == 1
    return cs[0]


def test_o4_wall_contact_signs():
    pl = ReferencePlant(Params(pin_angles=[], pin_protrusions=[]))
    r = pl.p.r0 + 1e-6
    ell = pl.p.R_d - 1e-6
    c = _one(pl, [r, 0, 0, 0, 0, 0])
    assert (c.Fx, c.Fy, c.tau) == (pytest.approx(-100.0, rel=1e-9), 0.0, 0.0)
    c = _one(pl, [r, 0, 0, 0, 0, 10.0])
    assert c.Fy == pytest.approx(-55.9999, rel=1e-6)
    assert c.tau == pytest.approx(-2.74394, rel=1e-5)  # friction brakes the spin
    assert c.tau == pytest.approx(-(ell - pl.p.eps) * 0.56 * 100 * pl.s(10 * ell), rel=1e-12)
    c = _one(pl, [0, r, 0, 0, 0, 10.0])
    assert c.Fx == pytest.approx(55.9999, rel=1e-6)
    assert c.Fy == pytest.approx(-100.0, rel=1e-9)
    assert c.tau == pytest.approx(-2.69994, rel=1e-5)
    c = _one(pl, [r, 0, 0, 0, 0.1, -0.1 / ell])  # rolling: no slip, no friction
    assert abs(c.f) < 1e-9 and abs(c.v_t) < 1e-15


def test_o4_pin_contact_signs():
    L = 1.1 * l_min(4)
    pl = ReferencePlant(Params(wall=False, pin_angles=[0.0], pin_protrusions=[L]))
    tip = pl.p.R_b - L
    c = _one(pl, [tip - pl.p.R_d + 1e-6, 0, 0, 0, 0, 0])
    assert c.Fx == pytest.approx(-K_PIN_DEFAULT * 1e-6, rel=1e-6)
    assert c.Fx == pytest.approx(-8150.10, rel=1e-6)
    assert abs(c.Fy) < 1e-9
    pl = ReferencePlant(Params(wall=False, pin_angles=[1.5 * math.pi], pin_protrusions=[L]))
    c = _one(pl, [0, -(tip - pl.p.R_d + 1e-6), 0, 0, 0, 10.0])
    assert c.Fx == pytest.approx(-652.007, rel=1e-5)
    assert c.Fy == pytest.approx(8150.10, rel=1e-6)
    assert c.tau == pytest.approx(-40.7498, rel=1e-5)


# ---------------------------------------------------------------- O6 (segmented contacts)
def test_o6_frictionless_shaftless_impacts_conserve_energy_and_lo():
    """k1 = c1 = 0, mu = 0: E and L_O constant through wall impacts (exercises the event loop)."""
    p = Params(k1=0.0, c1=0.0, mu_w=0.0, pin_angles=[], pin_protrusions=[])
    pl = ReferencePlant(p)
    q0 = [0, 0, 0, 0.05, 0.02, 2 * math.pi]
    # default atol: the energy error is atol-limited inside contacts (k_w delta * 1e-11 m per
    # step, ~6e-8 E over 11 hits); atol / 100 brings it to 1e-10 (convergence check).
    for atol_scale, tol_e, tol_l in [(1.0, 1e-7, 1e-9), (1e-2, 1e-9, 1e-10)]:
        atol = tuple(a * atol_scale for a in ATOL_DEFAULT)
        res = pl.simulate(q0, 2.0, dt_out=1e-3, rtol=1e-10, atol=atol)
        E = res.energy()
        L = res.angular_momentum()
        assert res.impacts("wall") == 11
        assert np.max(np.abs(E / E[0] - 1)) < tol_e
        assert np.max(np.abs(L / L[0] - 1)) < tol_l
        assert res.max_r() > p.r0
        assert res.y[5, -1] == pytest.approx(6.3152364, rel=1e-7)
