"""Forged FMU states (issue 19, item 10): a serialized state with a correct checksum whose model
holds a value the model refuses at initialization must be refused by fmi2DeSerializeFMUstate, with
a message that names the variable and its range; the state it was forged from still restores and
steps. The forger rewrites one f64 of the postcard payload (8 bytes, little endian) and frames and
checksums the blob anew (fmi_ctypes.build_blob), as any writer can."""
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
