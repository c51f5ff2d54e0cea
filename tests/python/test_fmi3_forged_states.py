"""Forged FMI 3.0 FMU states: the FMI 3.0 half of test_forged_states.py.

A serialized state with a correct checksum (any writer can frame and checksum a blob anew,
fmi3_ctypes.build_blob) but a content no instance of the FMU can have must be refused by
fmi3DeserializeFMUState with a message that names the variable and its range; the state it was
forged from still restores and steps. Forged here: a parameter out of its range, NaN / inf /
1e300 over every 8-byte offset of a rotor state mid-stick (its integrator's fields included),
NaN times of the calling-sequence state, and a phase of the FMI 3.0 state machine the FMU does
not have (Event Mode, the configuration modes)."""
import math
import struct

import pytest

import fmi3_ctypes as F
from conftest import LIVELY, PROJECT_FMUS, fmu3_path
from fmi3_ctypes import ERROR, OK

# (FMU, parameter values to recognise in the payload, bad value, words the refusal must contain)
CASES = {
    "rotor-mass": ("rotor", 2.46, -1.0, ["m = -1", "> 0"]),
    "rotor-stiffness": ("rotor", 1e8, float("nan"), ["wall.k", ">= 0"]),
    "pins-lead": ("pins", 1.25e-3, -1.0, ["lead = -1", "> 0"]),
    "controller-hold-time": ("controller", 5.0, -1.0, ["hold_time = -1", ">= 0"]),
}


@pytest.fixture(scope="module")
def binaries():
    opened = {}

    def get(name):
        if name not in opened:
            opened[name] = F.Binary(fmu3_path(name), tag="-forge")
        return opened[name]

    yield get
    for b in opened.values():
        b.close()


def refused(i, blob, *words):
    i.clear()
    st, s = i.deserialize(blob)
    assert st == ERROR, f"a forged state was accepted; log {i.log}"
    assert not s.value, "a refused blob must not produce a state"
    msg = i.last_message()
    assert "fmi3DeserializeFMUState" in msg, msg
    for w in words:
        assert w in msg, (w, msg)


def still_restores(i, blob):
    st, s = i.deserialize(blob)
    assert st == OK and s.value, i.log
    assert i.b.SetFMUState(i.c, s) == OK, i.log
    i.t = i.time()
    i.step()
    assert i.free_state(s) == OK


@pytest.mark.parametrize("case", list(CASES))
def test_a_forged_parameter_is_refused_on_restore(binaries, case):
    name, value, bad, words = CASES[case]
    b = binaries(name)
    i = b.instance("forge").step_mode(LIVELY.get(name))
    i.step()
    blob = i.serialize(i.get_state())
    magic, version, token, payload = F.parse_blob(blob)
    old = struct.pack("<d", value)
    spots = [k for k in range(len(payload) - 7) if payload[k:k + 8] == old]
    # the FMU's own copy of the parameter and the built model's (initialized: both present)
    assert len(spots) >= 2, f"{case}: {value} found at {spots}"
    for k in spots:
        refused(i, F.build_blob(magic, version, token, payload[:k] + struct.pack("<d", bad) + payload[k + 8:]),
                *words)
    still_restores(i, blob)
    i.free()


def test_nan_inf_or_huge_at_any_offset_of_a_mid_stick_state_is_refused_or_steps_finite(binaries):
    """NaN, inf or 1e300 written over every 8-byte offset of a rotor state with friction.law 1
    (the integrator's fields included), checksum made anew: fmi3DeserializeFMUState refuses it,
    or the restored state steps to finite outputs. Nothing crashes."""
    b = binaries("rotor")
    i = b.instance("forge").step_mode({**LIVELY["rotor"], "friction.law": 1})
    for _ in range(20):
        i.step()
    blob = i.serialize(i.get_state())
    t_state = i.t
    magic, version, token, payload = F.parse_blob(blob)
    vrs = [b.by_name[n].vr for n in ("x", "y", "r_max", "omega")]
    refused_n = accepted = stepped = 0
    for bad in (float("nan"), float("inf"), 1e300):
        for k in range(0, len(payload) - 7):
            forged = F.build_blob(magic, version, token, payload[:k] + struct.pack("<d", bad) + payload[k + 8:])
            i.clear()
            st, s2 = i.deserialize(forged)
            if st != OK:
                assert st == ERROR and "fmi3DeserializeFMUState" in i.last_message(), (k, st, i.log)
                refused_n += 1
                continue
            accepted += 1
            assert b.SetFMUState(i.c, s2) == OK, i.log
            r = i.do_step(t=t_state)
            if r.status == OK:
                stepped += 1
                st, vals = i.get("Float64", vrs)
                assert st == OK and all(math.isfinite(v) for v in vals), f"{bad} at byte {k}: {vals}"
            assert i.free_state(s2) == OK
    assert refused_n > 0 and refused_n + accepted == 3 * (len(payload) - 7)
    # Not vacuous: some forgeries (of fields the model does not check, e.g. solver counters)
    # are taken and step.
    assert stepped > 0, (refused_n, accepted)
    still_restores(i, blob)
    i.free()


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_non_finite_times_of_the_calling_sequence_are_refused(binaries, name):
    """The state's tail holds the communication point and the start time (f64, after the phase
    byte): NaN or inf there would pass every comparison of fmi3DoStep's time check."""
    b = binaries(name)
    i = b.instance("times").step_mode(LIVELY.get(name))
    i.step()
    blob = i.serialize(i.get_state())
    magic, version, token, payload = F.parse_blob(blob)
    k = len(payload) - F.PHASE_FROM_END + 1  # time f64, then start time f64
    for off in (k, k + 8):
        for bad in (float("nan"), float("inf"), -float("inf")):
            refused(i, F.build_blob(magic, version, token, payload[:off] + struct.pack("<d", bad) + payload[off + 8:]),
                    "not finite")
    # the honest tail carries the time the instance is at
    assert struct.unpack_from("<d", payload, k)[0] == i.t
    still_restores(i, blob)
    i.free()


@pytest.mark.parametrize("phase", ["EventMode", "ConfigurationMode", "ReconfigurationMode"])
@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_a_state_forged_into_a_mode_the_fmu_does_not_have_is_refused(binaries, name, phase):
    """No fmi3SerializeFMUState of these FMUs writes such a phase: they declare no Event Mode
    (hasEventMode false; eventModeUsed false at instantiation) and no structural parameters
    (without which there is no Configuration or Reconfiguration Mode)."""
    b = binaries(name)
    i = b.instance("phase").step_mode()
    i.step()
    try:
        refused(i, F.forge_phase(i, phase))
    finally:
        i.free()
