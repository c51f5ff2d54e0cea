"""Numerical and hostile-step faults (issue 9, item 6): a step that cannot meet the tolerance
(impossible stiffness, NaN from a bad parameter, tolerances at their minimum over a long step)
must end with fmi2Error and a message, never a hang; NaN parameters are refused when set.

Each fmi2DoStep that might not return runs in a child process (fault_runner.py) with a timeout:
a hang inside a C call cannot be interrupted from Python, not even by signal.alarm. A step must
answer within STEP_BUDGET seconds (default 10, env FMU_STEP_BUDGET_S): a master cannot cancel a
synchronous step, so a step that spins for minutes is a hang in practice. The rotor documents its
bound on internal steps per fmi2DoStep in models/src/rotor/integrator/mod.rs (DEFAULT_MAX_STEPS).
"""
import concurrent.futures
import json
import os
import pathlib
import subprocess
import sys

import pytest

import fmi_ctypes as F
from conftest import fmu_path

HERE = pathlib.Path(__file__).resolve().parent
STEP_BUDGET = float(os.environ.get("FMU_STEP_BUDGET_S", "10"))

# id: (fmu, start values, step, expected) -- expected "error" (must fail cleanly) or "answer"
# (fmi2OK, or fmi2Error with a message: either is fine, as long as it comes within the budget).
CASES = {
    "rotor-wall-stiffness-1e30-impact": ("rotor", {"wall.k": 1e30, "vx0": 0.5}, 0.1, "error"),
    "rotor-wall-stiffness-1e30-rubbing": ("rotor", {"wall.k": 1e30, "wall.mu": 10.0, "vx0": 0.5,
                                                    "omega0": 1000.0}, 0.1, "error"),
    "rotor-pin-stiffness-1e30-impact": ("rotor", {"pin.k": 1e30, "vx0": 0.5, "pin[1].protrusion": 0.002},
                                        0.1, "error"),
    "rotor-both-stiffness-1e30-fast": ("rotor", {"pin.k": 1e30, "wall.k": 1e30, "vx0": 1e3,
                                                 "pin[1].protrusion": 0.002}, 1.0, "error"),
    "rotor-denormal-inertia-overflows": ("rotor", {"I": 1e-300, "drive.torque": 1.0}, 0.1, "error"),
    "rotor-huge-load-overflows": ("rotor", {"load.fx": 1e300}, 0.1, "error"),
    "rotor-tiny-friction-regularisation": ("rotor", {"v_reg": 1e-300, "vx0": 0.5, "omega0": 100.0}, 1.0, "error"),
    "rotor-min-tolerances-long-step-with-impacts": ("rotor", {"rtol": 1e-13, "atol": 1e-20, "vx0": 0.5,
                                                              "omega0": 100.0, "drive.torque": 0.05}, 10.0, "answer"),
    "rotor-huge-step-from-rest": ("rotor", {}, 1e300, "answer"),
    "dahlquist-huge-step": ("dahlquist", {}, 1e300, "answer"),
    "pins-huge-step-while-moving": ("pins", {"command": 1}, 1e300, "answer"),
    "pins-huge-step-overloaded": ("pins", {"command": 1, "pin[1].force": 2000.0}, 1e300, "answer"),
    "controller-huge-step": ("controller", {}, 1e300, "answer"),
    "controller-tiny-sampling-period": ("controller", {"Ts": 1e-300}, 1e-3, "answer"),
}


def run_case(case):
    name, values, h, _ = CASES[case]
    spec = {"fmu": fmu_path(name), "values": values, "h": h}
    try:
        r = subprocess.run([sys.executable, str(HERE / "fault_runner.py"), json.dumps(spec)],
                           capture_output=True, text=True, timeout=STEP_BUDGET + 5, cwd=HERE)
    except subprocess.TimeoutExpired:
        return {"hang": True}
    return {"hang": False, "rc": r.returncode, "stdout": r.stdout, "stderr": r.stderr}


@pytest.fixture(scope="module")
def results():
    # Two at a time: the machine has two cores, and the hanging cases spin one each.
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        futures = {case: pool.submit(run_case, case) for case in CASES}
        return {case: f.result() for case, f in futures.items()}


@pytest.mark.parametrize("case", list(CASES))
def test_a_step_fails_cleanly_or_answers_in_time(results, case):
    name, values, h, expected = CASES[case]
    r = results[case]
    assert not r["hang"], (f"{name}: fmi2DoStep(t=0, h={h}) with {values} gave no answer within "
                           f"{STEP_BUDGET + 5:.0f} s and was killed (a hang, or a step bound far too large)")
    assert r["rc"] == 0, f"the FMU process died (rc {r['rc']}): {r['stderr'][-2000:]}"
    out = json.loads(r["stdout"].strip().splitlines()[-1])
    assert out["seconds"] <= STEP_BUDGET, (f"{name}: fmi2DoStep took {out['seconds']:.1f} s, more than the "
                                           f"{STEP_BUDGET:.0f} s budget; returned {out['status']}, {out['log']}")
    if expected == "error":
        assert out["status"] == F.ERROR, f"expected fmi2Error, got {out['status']}"
    assert out["status"] in (F.OK, F.ERROR), out
    if out["status"] == F.ERROR:
        assert out["log"], "fmi2Error without a message"
        msg = out["log"][-1]
        assert "fmi2DoStep" in msg and out["levels"][-1] == F.ERROR, msg
        # after a failed step: refused to go on, outputs readable and finite, reset recovers
        assert out["again"] == F.ERROR and any("state Error" in m for m in out["again_log"]), out
        assert out["get_status"] == F.OK and out["outputs_finite"], out
        assert out["reset"] == F.OK and out["after_reset_step"] == F.OK, out


# ---- bad parameter values are refused where they are set, or at initialization, by name ----------

@pytest.fixture(scope="module")
def rotor():
    b = F.Binary(fmu_path("rotor"))
    yield b
    b.close()


def test_rotor_refuses_nan_and_infinite_parameters_when_set(rotor):
    i = rotor.instance("nan-params")
    i.init()
    n = 0
    for v in rotor.by_type["Real"]:
        if v.causality not in ("parameter", "input"):
            continue
        for bad in (float("nan"), float("inf"), -float("inf")):
            assert i.set("Real", [v.valueReference], [bad]) == F.ERROR, v.name
            msg = i.last_message()
            assert "fmi2SetReal" in msg and v.name in msg, msg
            n += 1
    assert n >= 3 * 40
    # nothing got through: initialization succeeds with the defaults and a step works
    assert rotor.ExitInitializationMode(i.c) == F.OK, i.log
    assert i.do_step() == F.OK
    i.free()


@pytest.mark.parametrize("name,value", [
    ("m", -1.0), ("m", 0.0), ("R_b", 0.01), ("eps", 1.0), ("I", 0.0), ("wall.k", -1.0),
    ("pin.k", -1.0), ("wall.zeta", 11.0), ("v_reg", 0.0), ("rtol", 0.0), ("rtol", 1e-14),
    ("rtol", 1.0), ("atol", 0.0), ("atol", 1.0), ("x0", 1.0), ("pin[1].angle", 100.0),
])
def test_rotor_refuses_bad_parameters_at_initialization_by_name(rotor, name, value):
    i = rotor.instance("bad-param")
    i.init()
    st = i.set("Real", [rotor.by_name[name].valueReference], [value])
    if st == F.OK:  # no declared range: the model checks the whole set at exit
        assert rotor.ExitInitializationMode(i.c) == F.ERROR
    msg = i.last_message()
    assert msg is not None and name in msg, f"{name} = {value}: {i.log}"
    assert i.b.DoStep(i.c, 0.0, rotor.step, 1) == F.ERROR
    i.free()
