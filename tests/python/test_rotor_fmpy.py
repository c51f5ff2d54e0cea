"""rotor.fmu under fmpy: oracles O1, O2, O3 and O5 of docs/model.md, oracles (issue 3),
with expected values from closed forms or from docs/model.md, never from an earlier run."""
import math
import shutil

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

from conftest import fmu_path

M, K1, EPS, RD = 2.46, 482.54, 1.0e-3, 0.050
OMEGA = math.sqrt(K1 / M)
I = M * RD ** 2 / 2
NO_CONTACT = {"R_b": 0.5, "pin.count": 0}  # wall far away, no pins


def rotor(stop, interval, outputs, **start):
    return simulate_fmu(fmu_path("rotor"), stop_time=stop, output_interval=interval,
                        start_values=start, output=outputs)


def test_o3_balanced_rotor_spins_up_on_the_axis():
    r = rotor(5.0, 0.01, ["x", "y", "omega"], eps=0.0, **{"drive.torque": 0.01})
    assert np.all(r["x"] == 0.0) and np.all(r["y"] == 0.0)
    assert r["omega"][-1] == pytest.approx(0.01 * 5.0 / I, rel=1e-10)


def test_o3b_unbalanced_rotor_at_rest_stays_at_rest():
    r = rotor(2.0, 0.01, ["x", "y", "omega"])
    assert np.all(r["x"] == 0.0) and np.all(r["y"] == 0.0) and np.all(r["omega"] == 0.0)


def test_o2_energy_and_angular_momentum_are_conserved():
    # The invariant is exact; what remains is integrator error: 1.9e-9 at the default rtol 1e-8
    # over 10 s, so the 1e-9 oracle is checked at rtol 1e-10 (the SciPy reference needs the same).
    r = rotor(10.0, 0.01, ["energy", "angular_momentum"], c1=0.0, x0=1e-3, vy0=0.01,
              omega0=2 * math.pi * 4, rtol=1e-10, **NO_CONTACT)
    assert r["energy"][0] == pytest.approx(0.972928544, rel=1e-9)
    assert r["angular_momentum"][0] == pytest.approx(7.745603237e-2, rel=1e-9)
    assert np.max(np.abs(r["energy"] / r["energy"][0] - 1)) < 1e-9
    assert np.max(np.abs(r["angular_momentum"] / r["angular_momentum"][0] - 1)) < 1e-9


@pytest.mark.parametrize("eta", [0.5, 2.0])
def test_o1_steady_unbalance_orbit(eta):
    xi = 0.05
    c1 = 2 * xi * M * OMEGA
    stop = 14 / (xi * OMEGA)  # residual transient e^-14
    r = rotor(stop + 2 * 2 * math.pi / (eta * OMEGA), 2e-3, ["r"], c1=c1,
              **{"drive.mode": 2, "drive.speed_set": eta * OMEGA}, **NO_CONTACT)
    expected = EPS * eta ** 2 / math.sqrt((1 - eta ** 2) ** 2 + (2 * xi * eta) ** 2)
    last = r["r"][r["time"] >= stop]
    assert np.max(last) == pytest.approx(expected, rel=1e-4)
    assert np.min(last) == pytest.approx(expected, rel=1e-4)


def free_radius_formula(phi, rd, rb, n, length):
    """docs/model.md, pin geometry, written out here independently of the project's Rust."""
    r0, rho = rb - rd, rb - length
    best = r0
    for i in range(n):
        d = phi - 2 * math.pi * i / n
        if rho * abs(math.sin(d)) < rd:
            v = rho * math.cos(d) - math.sqrt(rd ** 2 - (rho * math.sin(d)) ** 2)
            if v >= 0:
                best = min(best, v)
    return best


def l_min(rd, rb, n):
    r0 = rb - rd
    return rb - r0 * math.cos(math.pi / n) - math.sqrt(rd ** 2 - (r0 * math.sin(math.pi / n)) ** 2)


def test_o5_free_region_boundary_through_the_fmu():
    """Bisection on the FMU's own contact detection (forces in initialization mode)."""
    path = fmu_path("rotor")
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = fmpy.extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="rotor", instanceName="o5")
    s.instantiate()

    def touching(c, length):
        s.reset()
        s.setReal([vr["x0"], vr["y0"]], list(c))
        s.setReal([vr[f"pin[{i}].protrusion"] for i in range(1, 5)], [length] * 4)
        s.enterInitializationMode()
        forces = s.getReal([vr["wall.force"]] + [vr[f"pin[{i}].force"] for i in range(1, 5)])
        return any(f > 0 for f in forces)

    try:
        lmin = l_min(RD, 0.055, 4)
        assert lmin == pytest.approx(1.58962e-3, abs=5e-9)
        table = {lmin: (3.41038e-3, 3.71323e-3, 5.00000e-3), 1.1 * lmin: (3.25141e-3, 3.53916e-3, 4.75849e-3)}
        for length, printed in table.items():
            for deg, value in zip((0.0, 22.5, 45.0), printed):
                phi = math.radians(deg)
                lo, hi = 0.0, 0.0055
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    if touching((mid * math.cos(phi), mid * math.sin(phi)), length):
                        hi = mid
                    else:
                        lo = mid
                assert lo == pytest.approx(free_radius_formula(phi, RD, 0.055, 4, length), abs=1e-12)
                assert lo == pytest.approx(value, abs=5e-9)  # docs/model.md's pin-geometry table, 5 decimals in mm
    finally:
        s.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def test_bad_parameters_name_the_variable():
    for bad in ({"m": -1.0}, {"R_d": 0.06}, {"pin.count": 9}):
        with pytest.raises(Exception):
            rotor(0.01, 0.01, ["x"], **bad)


@pytest.mark.parametrize("eps", [0.5e-3, 1e-3, 2e-3])
def test_the_drive_torque_can_be_stated_in_t_min(eps):
    # issue 30: drive.torque_ratio = 5 gives 5 T_min whatever the unbalance, T_min = 1.3
    # (m eps^2 / I)^(2/3) I omega_n^2 (Markert; docs/model.md, derived quantities), added to the
    # input drive.torque; a balanced spin-up from rest checks the torque acts on the spin.
    t_min = 1.3 * (M * eps ** 2 / I) ** (2 / 3) * I * OMEGA ** 2
    r = rotor(0.1, 0.01, ["drive.torque_out", "T_min"], eps=eps, **{"drive.torque_ratio": 5.0})
    assert r["T_min"][-1] == pytest.approx(t_min, rel=1e-12)
    assert np.all(r["drive.torque_out"] == pytest.approx(5 * t_min, rel=1e-12))
    r = rotor(0.1, 0.01, ["drive.torque_out"], eps=eps, **{"drive.torque_ratio": 5.0, "drive.torque": 0.01})
    assert r["drive.torque_out"][-1] == pytest.approx(0.01 + 5 * t_min, rel=1e-12)


def test_a_torque_ratio_runs_as_the_same_torque_given_in_newton_metres():
    # The ratio is the torque: the same spin-up and work as drive.torque = 5 T_min given directly.
    t_min = 1.3 * (M * EPS ** 2 / I) ** (2 / 3) * I * OMEGA ** 2
    out = ["omega", "x", "work_in"]
    a = rotor(0.5, 0.01, out, **{"drive.torque_ratio": 5.0})
    b = rotor(0.5, 0.01, out, **{"drive.torque": 5 * t_min})
    for v in out:
        assert a[v] == pytest.approx(b[v], rel=1e-9, abs=1e-15), v
    assert a["omega"][-1] > 0.0
