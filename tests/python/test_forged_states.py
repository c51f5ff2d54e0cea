"""Forged FMU states (issue 19, item 10): a serialized state with a correct checksum whose model
holds a value the model refuses at initialization must be refused by fmi2DeSerializeFMUstate, with
a message that names the variable and its range; the state it was forged from still restores and
steps. The forger rewrites one f64 of the postcard payload (8 bytes, little endian) and frames and
checksums the blob anew (fmi_ctypes.build_blob), as any writer can."""
import ctypes as C
import struct

import pytest

import fmi_ctypes as F
from conftest import LIVELY, fmu_path
from fmi_ctypes import ERROR, OK

# (FMU, parameter values to recognise in the payload, bad value, words the refusal must contain)
CASES = {
    "rotor-mass": ("rotor", 2.46, -1.0, ["m = -1", "> 0"]),
    "rotor-stiffness": ("rotor", 1e8, float("nan"), ["wall.k", ">= 0"]),
    "pins-lead": ("pins", 1.25e-3, -1.0, ["lead = -1", "> 0"]),
    "controller-hold-time": ("controller", 5.0, -1.0, ["hold_time = -1", ">= 0"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_forged_parameter_is_refused_on_restore(case):
    name, value, bad, words = CASES[case]
    b = F.Binary(fmu_path(name))
    try:
        i = b.instance("forge")
        i.step_complete(LIVELY.get(name))
        assert i.do_step() == OK, i.log
        s = i.get_state()
        blob = i.serialize(s)
        magic, version, guid, payload = F.parse_blob(blob)
        old = struct.pack("<d", value)
        spots = [k for k in range(len(payload) - 7) if payload[k:k + 8] == old]
        # the FMU's own copy of the parameter and the built model's (initialized: both present)
        assert len(spots) >= 2, f"{case}: {value} found at {spots}"
        for k in spots:
            forged = F.build_blob(magic, version, guid, payload[:k] + struct.pack("<d", bad) + payload[k + 8:])
            i.clear()
            st, s2 = i.deserialize(forged)
            assert st == ERROR, f"{case}: a state with {bad} at byte {k} was accepted"
            assert not s2.value
            msg = i.last_message()
            assert "fmi2DeSerializeFMUstate" in msg, msg
            for w in words:
                assert w in msg, (w, msg)
        # the untouched blob restores and steps
        st, s3 = i.deserialize(blob)
        assert st == OK and s3.value, i.log
        assert b.SetFMUstate(i.c, s3) == OK, i.log
        assert i.do_step() == OK, i.log
        i.free()
    finally:
        b.close()


def test_nan_inf_or_huge_at_any_offset_of_a_mid_stick_state_is_refused_or_steps_finite():
    """Issue 32 item 6: NaN, inf or 1e300 written over every 8-byte offset of a rotor state with
    friction.law 1 (the integrator's fields included), checksum made anew: fmi2DeSerializeFMUstate
    refuses it, or the restored state steps to finite outputs. Nothing crashes."""
    import math
    b = F.Binary(fmu_path("rotor"))
    try:
        i = b.instance("forge")
        i.step_complete({**LIVELY.get("rotor", {}), "friction.law": 1})
        for _ in range(20):
            assert i.do_step() == OK, i.log
        blob = i.serialize(i.get_state())
        t_state = i.t
        magic, version, guid, payload = F.parse_blob(blob)
        refused = accepted = stepped = 0
        for bad in (float("nan"), float("inf"), 1e300):
            for k in range(0, len(payload) - 7):
                forged = F.build_blob(magic, version, guid, payload[:k] + struct.pack("<d", bad) + payload[k + 8:])
                i.clear()
                st, s2 = i.deserialize(forged)
                if st != OK:
                    refused += 1
                    continue
                accepted += 1
                assert b.SetFMUstate(i.c, s2) == OK, i.log
                i.t = t_state
                if i.do_step() == OK:
                    stepped += 1
                    vrs = [b.by_name[n].valueReference for n in ("x", "y", "r_max", "omega")]
                    st, vals = i.get("Real", vrs)
                    assert st == OK and all(math.isfinite(v) for v in vals), f"{bad} at byte {k}: {vals}"
                b.FreeFMUstate(i.c, C.byref(s2))
        assert refused > 0 and refused + accepted == 3 * (len(payload) - 7)
        # Not vacuous: some forgeries (of fields the model does not check, e.g. solver counters)
        # are taken and step.
        assert stepped > 0, (refused, accepted)
        i.free()
    finally:
        b.close()
