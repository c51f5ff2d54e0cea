"""FMI misuse suite (issue 9, item 1): every fmi2 function of every packed FMU, called through
bare ctypes the way a buggy or hostile master would call it.

For each FMU: NULL component, NULL arrays with n > 0, unknown and wrong-type value references,
every function in every state where the standard forbids it, fmi2DoStep with bad steps and
communication points, NaN and infinite inputs, corrupt / truncated / random / foreign serialized
states, stale and foreign FMU-state pointers, fmi2FreeInstance(NULL), GetString pointer
validity. Each call must return the status the standard asks for (fmi2Error, or fmi2OK where the
call is legal), log a message that names the function (when there is an instance to log
through), and leave the process alive. Two instances evolve independently, and an instance
created on one thread is stepped on another.

The number of fmi2 calls tried is printed at the end of the session.
"""
import ctypes as C
import random
import struct
import threading

import pytest

import fmi_ctypes as F
from conftest import LIVELY, PROJECT_FMUS, Binaries, report_calls, fmu_path
from fmi_ctypes import ERROR, OK

STATES = ["Instantiated", "InitializationMode", "StepComplete", "Terminated", "Error"]

binary_for = Binaries(F.Binary, fmu_path)


@pytest.fixture(scope="module", autouse=True)
def _report_calls(request):
    yield from report_calls(request, binary_for, F.count_calls, "fmi2")


@pytest.fixture(params=PROJECT_FMUS)
def b(request):
    return binary_for(request.param)


def in_state(b, state):
    """A fresh instance in `state`."""
    i = b.instance(f"misuse-{state}")
    if state == "InitializationMode":
        i.init()
    elif state == "StepComplete":
        i.step_complete()
        assert i.do_step() == OK, i.log
    elif state == "Terminated":
        i.terminated()
    elif state == "Error":
        force_error_state(i)
    i.clear()
    return i


def force_error_state(i):
    """Drive an instance into the Error state. The Dahlquist model cannot fail, so for every FMU
    the same way is used: restore a (correctly checksummed) state whose phase field says Error.
    The Core tail is phase | time f64 | start f64 | stop Option<f64> (None: 1 byte) | dirty."""
    i.step_complete()
    s = i.get_state()
    blob = i.serialize(s)
    magic, version, guid, payload = F.parse_blob(blob)
    k = len(payload) - 19
    assert payload[k] == 2, "phase StepComplete expected in the state tail"
    forged = F.build_blob(magic, version, guid, payload[:k] + bytes([4]) + payload[k + 1:])
    st, e = i.deserialize(forged)
    assert st == OK, i.log
    assert i.b.SetFMUstate(i.c, e) == OK, i.log
    i.b.FreeFMUstate(i.c, C.byref(e))
    i.b.FreeFMUstate(i.c, C.byref(s))
    # proof it is in Error: a step is refused for the state
    assert i.b.DoStep(i.c, i.t, i.b.step, 1) == ERROR
    assert "state Error" in i.last_message(), i.log


def expect_error(i, function, status, *words):
    assert status == ERROR, f"{function}: expected fmi2Error, got {status}; log {i.log}"
    assert i.log, f"{function} returned fmi2Error without a log message"
    inst, st, cat, msg, fmt = i.log[-1]
    assert fmt == b"%s", "the logger must be called with a '%s' format"
    assert st == ERROR and cat == "logStatusError", i.log[-1]
    assert function in msg, f"message does not name {function}: {msg!r}"
    for w in words:
        assert w in msg, f"message {msg!r} lacks {w!r}"
    i.clear()


def expect_ok(i, function, status):
    assert status == OK, f"{function}: expected fmi2OK, got {status}; log {i.log}"
    errors = [e for e in i.log if e[1] >= F.WARNING]
    assert not errors, f"{function} returned OK but logged {errors}"


def vr_of(b, ty, prefer=("input", "parameter")):
    for c in prefer:
        for v in b.by_type[ty]:
            if v.causality == c:
                return v
    return b.by_type[ty][0] if b.by_type[ty] else None


def any_vr_not_of(b, ty):
    return next(v for v in b.vars if v.type != ty)


# -------------------------------------------------------------------------------------------------
# calls by name, with harmless arguments except for what a test breaks

def call(i, name, c=None, **kw):
    """Call fmi2<name> on component `c` (default: the instance's) with valid dummy arguments."""
    b = i.b
    c = i.c if c is None else c
    vr = (C.c_uint * 1)(0)
    dbl, it, st = (C.c_double * 1)(0.0), (C.c_int * 1)(0), (C.c_void_p * 1)()
    state = kw.get("state", C.c_void_p(0x1000))
    size = C.c_size_t(0)
    buf = C.create_string_buffer(64)
    cats = (C.c_char_p * 1)(b"logEvents")
    f = getattr(b, name)
    if name == "SetDebugLogging":
        return f(c, 1, 1, cats)
    if name in ("SetupExperiment",):
        return f(c, 0, 0.0, 0.0, 0, 0.0)
    if name in ("EnterInitializationMode", "ExitInitializationMode", "Terminate", "Reset", "CancelStep"):
        return f(c)
    if name in ("GetReal", "SetReal"):
        return f(c, vr, 1, dbl)
    if name in ("GetInteger", "GetBoolean", "SetInteger", "SetBoolean"):
        return f(c, vr, 1, it)
    if name == "GetString":
        return f(c, vr, 1, st)
    if name == "SetString":
        return f(c, vr, 1, (C.c_char_p * 1)(b"x"))
    if name == "GetFMUstate":
        s = F.c_state()
        return f(c, C.byref(s))
    if name == "SetFMUstate":
        return f(c, state)
    if name == "FreeFMUstate":
        s = F.c_state(state.value)
        return f(c, C.byref(s))
    if name == "SerializedFMUstateSize":
        return f(c, state, C.byref(size))
    if name == "SerializeFMUstate":
        return f(c, state, buf, 64)
    if name == "DeSerializeFMUstate":
        s = F.c_state()
        return f(c, buf, 64, C.byref(s))
    if name == "GetDirectionalDerivative":
        return f(c, vr, 1, vr, 1, dbl, dbl)
    if name in ("SetRealInputDerivatives", "GetRealOutputDerivatives"):
        return f(c, vr, 1, it, dbl)
    if name == "DoStep":
        return f(c, i.t, b.step, 1)
    if name in ("GetStatus", "GetIntegerStatus"):
        return f(c, F.DO_STEP_STATUS, it)
    if name == "GetRealStatus":
        return f(c, F.LAST_SUCCESSFUL_TIME, dbl)
    if name == "GetBooleanStatus":
        return f(c, F.TERMINATED, it)
    if name == "GetStringStatus":
        return f(c, F.PENDING_STATUS, st)
    raise KeyError(name)


WITH_COMPONENT = [n[4:] for n in F.SIGNATURES
                  if n not in ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2FreeInstance")]


def test_platform_and_version(b):
    assert b.GetTypesPlatform() == b"default"
    assert b.GetVersion() == b"2.0"


def test_null_component_is_refused_by_every_function(b):
    """No instance, so nothing to log through: fmi2Error and no crash."""
    i = b.instance("null-component")
    for name in WITH_COMPONENT:
        st = call(i, name, c=C.c_void_p(0))
        assert st == ERROR, f"fmi2{name}(NULL, ...) returned {st}"
    b.FreeInstance(None)  # legal no-op
    b.FreeInstance(C.c_void_p(0))
    # the real instance is untouched by all that and still works
    assert not i.log
    i.step_complete()
    assert i.do_step() == OK
    i.free()


def test_instantiate_refuses_bad_arguments(b):
    cb = F.CallbackFunctions(F._logger, F.ALLOC(), F.FREE(), F.STEP_FINISHED(), 999_001)
    F._logs[999_001] = []
    log = F._logs[999_001]
    guid = b.guid.encode()
    cases = [
        ("NULL instanceName", (None, F.CO_SIMULATION, guid, None, C.byref(cb), 0, 0), "instanceName"),
        ("empty instanceName", (b"", F.CO_SIMULATION, guid, None, C.byref(cb), 0, 0), "instanceName"),
        ("model exchange", (b"i", F.MODEL_EXCHANGE, guid, None, C.byref(cb), 0, 0), "fmi2CoSimulation"),
        ("bad fmuType", (b"i", 77, guid, None, C.byref(cb), 0, 0), "77"),
        ("NULL GUID", (b"i", F.CO_SIMULATION, None, None, C.byref(cb), 0, 0), "fmuGUID"),
        ("wrong GUID", (b"i", F.CO_SIMULATION, b"{00000000-0000-0000-0000-000000000000}", None,
                        C.byref(cb), 0, 0), "GUID"),
        ("other case GUID", (b"i", F.CO_SIMULATION, guid.upper(), None, C.byref(cb), 0, 0), "GUID"),
    ]
    for what, args, word in cases:
        log.clear()
        c = b.Instantiate(*args)
        assert not c, f"{what}: fmi2Instantiate must return NULL"
        assert log, f"{what}: no log message"
        assert "fmi2Instantiate" in log[-1][3] and word in log[-1][3], (what, log[-1])
        assert log[-1][1] == ERROR
    # NULL callback struct: NULL, nothing to log through
    assert not b.Instantiate(b"i", F.CO_SIMULATION, guid, None, None, 0, 0)
    # resource location may be anything, visible/loggingOn are ignored or honoured: legal
    c = b.Instantiate(b"i", F.CO_SIMULATION, guid, b"file:///nonexistent/%%%", C.byref(cb), 1, 1)
    assert c
    b.FreeInstance(c)


def test_null_logger_is_tolerated(b):
    i = b.instance("no-logger", logger=False)
    for name in WITH_COMPONENT:  # most of these are errors in Instantiated: all log into NULL
        call(i, name)
    i.free()
    i = b.instance("no-logger", logger=False)
    i.step_complete()
    assert i.b.DoStep(i.c, -1.0, -1.0, 1) == ERROR
    assert i.do_step() == OK
    i.free()


# -------------------------------------------------------------------------------------------------
# calling sequence

ALLOWED = {
    "SetupExperiment": {"Instantiated"},
    "EnterInitializationMode": {"Instantiated"},
    "ExitInitializationMode": {"InitializationMode"},
    "Terminate": {"StepComplete"},
    "DoStep": {"StepComplete"},
    "GetReal": {"InitializationMode", "StepComplete", "Terminated", "Error"},
    "GetInteger": {"InitializationMode", "StepComplete", "Terminated", "Error"},
    "GetBoolean": {"InitializationMode", "StepComplete", "Terminated", "Error"},
    "GetString": {"InitializationMode", "StepComplete", "Terminated", "Error"},
    "SetReal": {"Instantiated", "InitializationMode", "StepComplete"},
    "SetInteger": {"Instantiated", "InitializationMode", "StepComplete"},
    "SetBoolean": {"Instantiated", "InitializationMode", "StepComplete"},
    "SetString": {"Instantiated", "InitializationMode", "StepComplete"},
    "GetRealStatus": {"StepComplete", "Terminated", "Error"},
    "GetBooleanStatus": {"StepComplete", "Terminated", "Error"},
}
# Defined only for asynchronous steps, or declared unsupported by the capability flags.
NEVER = ["GetStatus", "GetIntegerStatus", "GetStringStatus", "CancelStep", "GetDirectionalDerivative",
         "SetRealInputDerivatives", "GetRealOutputDerivatives"]


def typed_call(i, name):
    """Get*/Set* with a real variable of the function's type (an input where there is one), or
    with n = 0 when the FMU has no variable of that type."""
    ty = name[3:]
    v = vr_of(i.b, ty)
    if v is None:
        vr, n = None, 0
    else:
        vr, n = (C.c_uint * 1)(v.valueReference), 1
    f = getattr(i.b, name)
    if ty == "Real":
        val = (C.c_double * 1)(float(v.start) if v is not None and v.start is not None else 0.0)
    elif ty in ("Integer", "Boolean"):
        start = v.start if v is not None else None
        val = (C.c_int * 1)(int(start in ("true", True)) if ty == "Boolean" else int(start or 0))
    elif name == "GetString":
        val = (C.c_void_p * 1)()
    else:
        val = (C.c_char_p * 1)((v.start or "").encode() if v is not None else b"")
    return f(i.c, vr, n, val), v


@pytest.mark.parametrize("state", STATES)
def test_forbidden_calls_in_each_state_are_refused_and_logged(b, state):
    i = in_state(b, state)
    tried = 0
    for name, allowed in ALLOWED.items():
        if state in allowed:
            continue
        if name.startswith(("Get", "Set")) and name[3:] in ("Real", "Integer", "Boolean", "String"):
            st, _ = typed_call(i, name)
        else:
            st = call(i, name)
        expect_error(i, f"fmi2{name}", st, f"state {state}")
        tried += 1
    for name in NEVER:
        expect_error(i, f"fmi2{name}", call(i, name))
    assert tried > 0
    # the refusals changed nothing: the instance is still in `state` and goes on from there
    if state == "Instantiated":
        i.step_complete()
        assert i.do_step() == OK
    elif state == "InitializationMode":
        assert b.ExitInitializationMode(i.c) == OK
    elif state == "StepComplete":
        assert i.do_step() == OK
    else:
        assert b.Reset(i.c) == OK
        i.step_complete()
        assert i.do_step() == OK
    i.free()


@pytest.mark.parametrize("state", STATES)
def test_legal_calls_in_each_state_succeed(b, state):
    i = in_state(b, state)
    for name, allowed in ALLOWED.items():
        if state not in allowed or name in ("DoStep", "Terminate", "ExitInitializationMode",
                                            "EnterInitializationMode", "SetupExperiment"):
            continue
        if name[3:] in ("Real", "Integer", "Boolean", "String"):
            st, v = typed_call(i, name)
            if v is not None and name.startswith("Set"):
                settable = v.causality == "input" or (
                    v.causality == "parameter" and (state != "StepComplete" or v.variability == "tunable"))
                if not settable:
                    # an output, or a fixed parameter after initialization: refused, naming it
                    expect_error(i, f"fmi2{name}", st, v.name, "cannot be set")
                    continue
            expect_ok(i, f"fmi2{name}", st)
        else:
            expect_ok(i, f"fmi2{name}", call(i, name))
    # always legal: debug logging, and the FMU-state functions
    expect_ok(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 0, 0, None))
    s = i.get_state()
    blob = i.serialize(s)
    st, s2 = i.deserialize(blob)
    expect_ok(i, "fmi2DeSerializeFMUstate", st)
    expect_ok(i, "fmi2SetFMUstate", b.SetFMUstate(i.c, s2))
    expect_ok(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(s2)))
    assert not s2.value, "fmi2FreeFMUstate must set the pointer to NULL"
    expect_ok(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(s)))
    expect_ok(i, "fmi2Reset", b.Reset(i.c))
    i.free()


def test_status_getters_report_time_and_not_terminated(b):
    i = in_state(b, "StepComplete")
    t = C.c_double(-1.0)
    expect_ok(i, "fmi2GetRealStatus", b.GetRealStatus(i.c, F.LAST_SUCCESSFUL_TIME, C.byref(t)))
    assert t.value == pytest.approx(i.t, rel=1e-12)
    flag = C.c_int(7)
    expect_ok(i, "fmi2GetBooleanStatus", b.GetBooleanStatus(i.c, F.TERMINATED, C.byref(flag)))
    assert flag.value == 0
    # wrong kinds and unknown kinds
    for kind in (F.DO_STEP_STATUS, F.PENDING_STATUS, F.TERMINATED, -1, 99):
        expect_error(i, "fmi2GetRealStatus", b.GetRealStatus(i.c, kind, C.byref(t)))
    for kind in (F.DO_STEP_STATUS, F.PENDING_STATUS, F.LAST_SUCCESSFUL_TIME, -1, 99):
        expect_error(i, "fmi2GetBooleanStatus", b.GetBooleanStatus(i.c, kind, C.byref(flag)))
    for kind in (0, 1, 2, 3, -5, 1 << 30):
        for name in ("GetStatus", "GetIntegerStatus", "GetStringStatus"):
            out = (C.c_int * 2)() if name != "GetStringStatus" else (C.c_void_p * 2)()
            expect_error(i, f"fmi2{name}", getattr(b, name)(i.c, kind, out))
    i.free()


def test_double_initialization_and_double_terminate_are_refused(b):
    i = b.instance()
    i.init()
    expect_error(i, "fmi2EnterInitializationMode", b.EnterInitializationMode(i.c), "InitializationMode")
    expect_error(i, "fmi2SetupExperiment", b.SetupExperiment(i.c, 0, 0.0, 0.0, 0, 0.0), "InitializationMode")
    assert b.ExitInitializationMode(i.c) == OK
    expect_error(i, "fmi2ExitInitializationMode", b.ExitInitializationMode(i.c), "StepComplete")
    assert b.Terminate(i.c) == OK
    expect_error(i, "fmi2Terminate", b.Terminate(i.c), "Terminated")
    expect_error(i, "fmi2DoStep", b.DoStep(i.c, i.t, b.step, 1), "Terminated")
    i.free()


def test_setup_experiment_refuses_bad_times(b):
    for start, stop_defined, stop in [(float("nan"), 0, 0.0), (float("inf"), 0, 0.0), (-float("inf"), 0, 0.0),
                                      (1.0, 1, 0.5), (0.0, 1, float("nan")), (0.0, 1, -1.0)]:
        i = b.instance()
        expect_error(i, "fmi2SetupExperiment", b.SetupExperiment(i.c, 0, 0.0, start, stop_defined, stop))
        i.free()
    # tolerance is advisory: any value is accepted
    i = b.instance()
    expect_ok(i, "fmi2SetupExperiment", b.SetupExperiment(i.c, 1, float("nan"), 0.0, 0, 0.0))
    i.free()


# -------------------------------------------------------------------------------------------------
# bad arguments

def test_null_arrays_with_nonzero_length_are_refused(b):
    i = in_state(b, "InitializationMode")
    for ty in ("Real", "Integer", "Boolean", "String"):
        v = vr_of(b, ty) or any_vr_not_of(b, "String")
        vr = (C.c_uint * 1)(v.valueReference)
        get, set_ = getattr(b, "Get" + ty), getattr(b, "Set" + ty)
        ctype = {"Real": C.c_double, "Integer": C.c_int, "Boolean": C.c_int, "String": C.c_void_p}[ty]
        out = (ctype * 1)()
        expect_error(i, f"fmi2Get{ty}", get(i.c, None, 1, out), "NULL")
        expect_error(i, f"fmi2Get{ty}", get(i.c, vr, 1, None), "NULL")
        expect_error(i, f"fmi2Get{ty}", get(i.c, None, 3, None), "NULL")
        expect_error(i, f"fmi2Set{ty}", set_(i.c, None, 1, None), "NULL")
        inval = (ctype * 1)() if ty != "String" else (C.c_char_p * 1)(b"x")
        expect_error(i, f"fmi2Set{ty}", set_(i.c, None, 1, inval), "NULL")
        expect_error(i, f"fmi2Set{ty}", set_(i.c, vr, 1, None), "NULL")
        # n = 0 with NULL arrays is a legal no-op
        expect_ok(i, f"fmi2Get{ty}", get(i.c, None, 0, None))
        expect_ok(i, f"fmi2Set{ty}", set_(i.c, None, 0, None))
    # a NULL string inside the array of fmi2SetString
    vs = [v for v in b.by_type["String"]]
    vr = (C.c_uint * 1)(vs[0].valueReference if vs else 0)
    expect_error(i, "fmi2SetString", b.SetString(i.c, vr, 1, (C.c_char_p * 1)(None)), "NULL")
    # debug logging: NULL array, NULL entry, unknown category
    expect_error(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 1, 2, None), "NULL")
    expect_error(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 1, 1, (C.c_char_p * 1)(None)), "NULL")
    expect_error(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 1, 1, (C.c_char_p * 1)(b"noSuchCategory")),
                 "noSuchCategory")
    expect_ok(i, "fmi2SetDebugLogging",
              b.SetDebugLogging(i.c, 1, 2, (C.c_char_p * 2)(b"logEvents", b"logStatusError")))
    expect_ok(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 0, 0, None))
    # unsupported functions with NULL everything
    expect_error(i, "fmi2GetDirectionalDerivative", b.GetDirectionalDerivative(i.c, None, 5, None, 5, None, None))
    expect_error(i, "fmi2SetRealInputDerivatives", b.SetRealInputDerivatives(i.c, None, 5, None, None))
    expect_error(i, "fmi2GetRealOutputDerivatives", b.GetRealOutputDerivatives(i.c, None, 5, None, None))
    assert b.ExitInitializationMode(i.c) == OK
    for kind, name in ((F.LAST_SUCCESSFUL_TIME, "GetRealStatus"), (F.TERMINATED, "GetBooleanStatus"),
                       (F.DO_STEP_STATUS, "GetStatus"), (F.DO_STEP_STATUS, "GetIntegerStatus"),
                       (F.PENDING_STATUS, "GetStringStatus")):
        expect_error(i, f"fmi2{name}", getattr(b, name)(i.c, kind, None))
    i.free()


def test_null_pointers_to_state_functions_are_refused(b):
    i = in_state(b, "StepComplete")
    s = i.get_state()
    size = C.c_size_t()
    expect_error(i, "fmi2GetFMUstate", b.GetFMUstate(i.c, None), "NULL")
    expect_error(i, "fmi2SetFMUstate", b.SetFMUstate(i.c, None))
    expect_error(i, "fmi2SerializedFMUstateSize", b.SerializedFMUstateSize(i.c, s, None), "NULL")
    expect_error(i, "fmi2SerializedFMUstateSize", b.SerializedFMUstateSize(i.c, None, C.byref(size)))
    assert b.SerializedFMUstateSize(i.c, s, C.byref(size)) == OK and size.value > 0
    expect_error(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, s, None, size.value), "NULL")
    expect_error(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, None, C.create_string_buffer(size.value),
                                                                 size.value))
    small = C.create_string_buffer(size.value)
    expect_error(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, s, small, size.value - 1), "too small")
    expect_error(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, s, small, 0), "too small")
    # a bigger buffer than needed is fine
    big = C.create_string_buffer(size.value + 100)
    expect_ok(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, s, big, size.value + 100))
    new = F.c_state()
    expect_error(i, "fmi2DeSerializeFMUstate", b.DeSerializeFMUstate(i.c, None, size.value, C.byref(new)), "NULL")
    expect_error(i, "fmi2DeSerializeFMUstate", b.DeSerializeFMUstate(i.c, big, size.value, None), "NULL")
    assert not new.value
    # freeing nothing is legal
    expect_ok(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, None))
    expect_ok(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(F.c_state())))
    expect_ok(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(s)))
    i.free()


def test_unknown_value_references_are_refused_before_anything_is_written(b):
    i = in_state(b, "StepComplete")
    unknown = [b.max_vr + 1, b.max_vr + 1000, 2**31 - 1, 2**31, 2**32 - 1]
    for ty in ("Real", "Integer", "Boolean", "String"):
        good = [v.valueReference for v in b.by_type[ty]][:3]
        for bad in unknown:
            for vrs in ([bad], good + [bad], [bad] + good):
                sentinel = None if ty == "String" else (-12345.5 if ty == "Real" else -12345)
                st, out = i.get(ty, vrs, sentinel=sentinel)
                expect_error(i, f"fmi2Get{ty}", st, str(bad))
                if ty != "String":
                    assert out == [sentinel] * len(vrs), f"fmi2Get{ty} wrote values before refusing"
                else:
                    assert out == [None] * len(vrs), "fmi2GetString wrote values before refusing"
            inputs = [v.valueReference for v in b.by_type[ty] if v.causality == "input"][:3]
            for vrs in ([bad], inputs + [bad], [bad] + inputs):
                vals = {"Real": [0.0], "Integer": [0], "Boolean": [0], "String": ["x"]}[ty] * len(vrs)
                expect_error(i, f"fmi2Set{ty}", i.set(ty, vrs, vals), str(bad))
    # a refused set writes nothing, not even the valid references before the bad one
    ins = [v for v in b.by_type["Real"] if v.causality == "input"][:3]
    vrs = [v.valueReference for v in ins]
    st, before = i.get("Real", vrs)
    assert st == OK
    expect_error(i, "fmi2SetReal", i.set("Real", vrs + [b.max_vr + 1], [x + 0.5 for x in before] + [0.0]))
    assert i.get("Real", vrs) == (OK, before), "fmi2SetReal wrote values before refusing"
    assert i.do_step() == OK
    i.free()


def test_wrong_type_value_references_are_refused(b):
    i = in_state(b, "InitializationMode")
    for ty in ("Real", "Integer", "Boolean", "String"):
        for v in b.vars:
            if v.type == ty:
                continue
            st, _ = i.get(ty, [v.valueReference])
            expect_error(i, f"fmi2Get{ty}", st, v.name)
            val = {"Real": [0.0], "Integer": [0], "Boolean": [0], "String": ["x"]}[ty]
            expect_error(i, f"fmi2Set{ty}", i.set(ty, [v.valueReference], val), v.name)
    i.free()


def test_outputs_and_calculated_parameters_cannot_be_set(b):
    for state in ("Instantiated", "InitializationMode", "StepComplete"):
        i = in_state(b, state)
        for v in b.vars:
            if v.causality in ("output", "calculatedParameter") or \
                    (state == "StepComplete" and v.causality == "parameter" and v.variability != "tunable"):
                val = {"Real": [0.0], "Integer": [0], "Boolean": [0], "String": ["x"]}[v.type]
                expect_error(i, f"fmi2Set{v.type}", i.set(v.type, [v.valueReference], val), v.name)
        i.free()


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), -0.0 * float("nan")])
def test_nan_and_infinite_reals_are_refused_and_leave_the_value(b, bad):
    """Every settable Real, as a parameter in initialization and as an input between steps."""
    i = in_state(b, "InitializationMode")
    j = in_state(b, "StepComplete")
    tried = 0
    for inst, causalities in ((i, ("parameter", "input")), (j, ("input",))):
        for v in b.by_type["Real"]:
            if v.causality not in causalities:
                continue
            (st, before) = inst.get("Real", [v.valueReference])
            assert st == OK
            expect_error(inst, "fmi2SetReal", inst.set("Real", [v.valueReference], [bad]), v.name)
            st, after = inst.get("Real", [v.valueReference])
            assert st == OK and after == before, f"{v.name} changed to {after} by a refused set"
            tried += 1
    assert tried > 0
    assert b.ExitInitializationMode(i.c) == OK
    assert i.do_step() == OK and j.do_step() == OK
    i.free()
    j.free()


def test_integers_outside_their_declared_range_are_refused(b):
    i = in_state(b, "InitializationMode")
    tried = 0
    for v in b.by_type["Integer"]:
        if v.causality not in ("parameter", "input"):
            continue
        for bad in ([int(v.min) - 1] if v.min is not None else []) + \
                   ([int(v.max) + 1] if v.max is not None else []) + [-2**31, 2**31 - 1]:
            if (v.min is None or bad >= int(v.min)) and (v.max is None or bad <= int(v.max)):
                continue
            expect_error(i, "fmi2SetInteger", i.set("Integer", [v.valueReference], [bad]), v.name)
            tried += 1
    if b.by_type["Integer"] and any(v.min is not None for v in b.by_type["Integer"] if v.causality != "output"):
        assert tried > 0
    assert b.ExitInitializationMode(i.c) == OK
    i.free()


# -------------------------------------------------------------------------------------------------
# fmi2DoStep

def test_do_step_refuses_bad_steps_and_communication_points(b):
    i = in_state(b, "StepComplete")
    t, h = i.t, b.step
    nan, inf = float("nan"), float("inf")
    bad = [
        (t, -h), (t, 0.0), (t, -0.0), (t, nan), (t, inf), (t, -inf), (t, -1e300), (t, 5e-324 * -1),
        (nan, h), (inf, h), (-inf, h),
        (t + 1.0, h), (t - h, h), (t + 1e-6, h), (0.0 if t > 0 else 1.0, h), (-1.0, h), (t * (1 + 1e-6), h),
    ]
    for (tc, hc) in bad:
        expect_error(i, "fmi2DoStep", b.DoStep(i.c, tc, hc, 1), "fmi2DoStep")
    # none of these changed the instance: a correct step follows, and the time is where it was
    tt = C.c_double()
    assert b.GetRealStatus(i.c, F.LAST_SUCCESSFUL_TIME, C.byref(tt)) == OK and tt.value == t
    assert i.do_step() == OK
    # a master's accumulated rounding is tolerated
    expect_ok(i, "fmi2DoStep", b.DoStep(i.c, i.t * (1 + 1e-12), h, 0))
    i.free()


def test_do_step_honours_the_stop_time(b):
    i = b.instance()
    i.step_complete(stop=b.stop)
    expect_error(i, "fmi2DoStep", b.DoStep(i.c, 0.0, b.stop * 2, 1), "stop time")
    expect_error(i, "fmi2DoStep", b.DoStep(i.c, 0.0, 1e300, 1), "stop time")
    # exactly to the stop time is fine (a few steps of the default size)
    assert i.do_step(b.step) == OK
    i.free()


def test_do_step_with_a_tiny_step_is_legal(b):
    i = in_state(b, "StepComplete")
    expect_ok(i, "fmi2DoStep", b.DoStep(i.c, i.t, 1e-12, 1))
    i.free()


# -------------------------------------------------------------------------------------------------
# serialized FMU states

def valid_blob(b):
    i = b.instance("blob")
    i.step_complete(LIVELY.get(b.ident))
    for _ in range(3):
        assert i.do_step() == OK
    s = i.get_state()
    blob = i.serialize(s)
    return i, s, blob


def refused_blob(i, blob, *words):
    st, s = i.deserialize(blob)
    expect_error(i, "fmi2DeSerializeFMUstate", st, *words)
    assert not s.value, "a refused blob must not produce a state"


def test_truncated_serialized_states_are_refused(b):
    i, s, blob = valid_blob(b)
    for n in range(len(blob)):
        refused_blob(i, blob[:n])
    # and the valid one is accepted, into a new state and over an existing one
    st, s2 = i.deserialize(blob)
    assert st == OK and s2.value
    st, s3 = i.deserialize(blob, into=s2)
    assert st == OK and s3.value == s2.value
    assert b.SetFMUstate(i.c, s2) == OK
    i.free()


def test_bit_flipped_serialized_states_are_refused(b):
    i, s, blob = valid_blob(b)
    rng = random.Random(9)
    for k in range(len(blob)):
        for bit in (range(8) if k < 28 else [rng.randrange(8)]):
            bad = bytearray(blob)
            bad[k] ^= 1 << bit
            refused_blob(i, bytes(bad))
    i.free()


def test_random_and_malformed_serialized_states_are_refused(b):
    i, s, blob = valid_blob(b)
    magic, version, guid, payload = F.parse_blob(blob)
    rng = random.Random(2024)
    for n in list(range(1, 40)) + [rng.randrange(40, 5000) for _ in range(60)]:
        refused_blob(i, bytes(rng.randrange(256) for _ in range(n)))
    # random bytes behind a valid header
    for _ in range(30):
        refused_blob(i, blob[:28 + len(guid)] + bytes(rng.randrange(256) for _ in range(len(payload) + 8)))
    refused_blob(i, blob + b"\0", "trailing")
    refused_blob(i, blob + blob, "trailing")
    # well-formed, correctly checksummed, but wrong
    refused_blob(i, F.build_blob(b"FMI2RSSX", version, guid, payload), "magic")
    refused_blob(i, F.build_blob(magic, (version[0] + 1, version[1]), guid, payload), "version")
    refused_blob(i, F.build_blob(magic, (0xFFFFFFFF, version[1]), guid, payload), "version")
    refused_blob(i, F.build_blob(magic, (version[0], version[1] + 1), guid, payload), "state version")
    refused_blob(i, F.build_blob(magic, version, guid[:-1] + b"0", payload), "GUID")
    refused_blob(i, F.build_blob(magic, version, b"", payload), "GUID")
    refused_blob(i, F.build_blob(magic, version, guid, payload, plen=2**64 - 1))
    refused_blob(i, F.build_blob(magic, version, guid, payload, plen=len(payload) + 1))
    refused_blob(i, F.build_blob(magic, version, guid, payload[: len(payload) // 2]), "decode")
    refused_blob(i, F.build_blob(magic, version, guid, b""), "decode")
    refused_blob(i, F.build_blob(magic, version, guid, b"\xff" * len(payload)), "decode")
    # a GUID length field pointing far beyond the blob
    bad = bytearray(blob)
    bad[16:20] = struct.pack("<I", 0xFFFFFFFF)
    refused_blob(i, bytes(bad), "truncated")
    # deserializing over an existing state with a bad blob leaves that state intact
    st, s2 = i.deserialize(blob[:-1], into=F.c_state(s.value))
    expect_error(i, "fmi2DeSerializeFMUstate", st)
    assert b.SetFMUstate(i.c, s) == OK
    assert i.do_step() == OK
    i.free()


def test_a_state_of_another_fmu_is_refused(b):
    i, _, _ = valid_blob(b)
    for other in PROJECT_FMUS:
        if other == b.ident:
            continue
        j, _, blob = valid_blob(binary_for(other))
        refused_blob(i, blob, "GUID")
        j.free()
    i.free()


# -------------------------------------------------------------------------------------------------
# FMU-state pointers

def test_double_free_and_use_after_free_of_an_fmu_state_are_refused(b):
    i = in_state(b, "StepComplete")
    s = i.get_state()
    stale = F.c_state(s.value)
    assert b.FreeFMUstate(i.c, C.byref(s)) == OK
    assert s.value is None
    size = C.c_size_t()
    expect_error(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(F.c_state(stale.value))), "freed")
    expect_error(i, "fmi2SetFMUstate", b.SetFMUstate(i.c, stale), "freed")
    expect_error(i, "fmi2SerializedFMUstateSize", b.SerializedFMUstateSize(i.c, stale, C.byref(size)), "freed")
    expect_error(i, "fmi2SerializeFMUstate", b.SerializeFMUstate(i.c, stale, C.create_string_buffer(8192), 8192),
                 "freed")
    into = F.c_state(stale.value)
    expect_error(i, "fmi2GetFMUstate", b.GetFMUstate(i.c, C.byref(into)), "freed")
    assert into.value == stale.value, "a refused fmi2GetFMUstate must not change *state"
    s2 = i.get_state()
    blob = i.serialize(s2)
    st, _ = i.deserialize(blob, into=F.c_state(stale.value)) if stale.value != s2.value else (ERROR, None)
    if stale.value != s2.value:  # (the allocator may legitimately hand the same address out again)
        expect_error(i, "fmi2DeSerializeFMUstate", st, "freed")
    # garbage pointers, and the component pointer itself used as a state
    for p in (0x1, 0xdeadbeef, 0x7fffffffffff, C.addressof(size), i.c):
        expect_error(i, "fmi2SetFMUstate", b.SetFMUstate(i.c, C.c_void_p(p)))
        expect_error(i, "fmi2FreeFMUstate", b.FreeFMUstate(i.c, C.byref(F.c_state(p))))
        expect_error(i, "fmi2SerializedFMUstateSize", b.SerializedFMUstateSize(i.c, C.c_void_p(p), C.byref(size)))
    assert i.do_step() == OK
    i.free()


def test_fmu_state_of_another_instance_is_refused(b):
    a = in_state(b, "StepComplete")
    o = in_state(b, "StepComplete")
    s = a.get_state()
    size = C.c_size_t()
    expect_error(o, "fmi2SetFMUstate", b.SetFMUstate(o.c, s), "not created by this instance")
    expect_error(o, "fmi2FreeFMUstate", b.FreeFMUstate(o.c, C.byref(F.c_state(s.value))), "not created")
    expect_error(o, "fmi2SerializedFMUstateSize", b.SerializedFMUstateSize(o.c, s, C.byref(size)), "not created")
    expect_error(o, "fmi2GetFMUstate", b.GetFMUstate(o.c, C.byref(F.c_state(s.value))), "not created")
    # the owner still has it
    assert b.SetFMUstate(a.c, s) == OK
    assert b.FreeFMUstate(a.c, C.byref(s)) == OK
    # and a state of another FMU's instance
    other = binary_for(next(n for n in PROJECT_FMUS if n != b.ident))
    x = in_state(other, "StepComplete")
    xs = x.get_state()
    expect_error(o, "fmi2SetFMUstate", b.SetFMUstate(o.c, xs), "not created")
    assert other.FreeFMUstate(x.c, C.byref(xs)) == OK
    x.free()
    # freeing an instance frees its states: a state of a freed instance is refused by a live one
    d = in_state(b, "StepComplete")
    ds = d.get_state()
    d.free()
    expect_error(o, "fmi2SetFMUstate", b.SetFMUstate(o.c, ds))
    assert o.do_step() == OK
    a.free()
    o.free()


def test_restoring_a_state_restores_the_time(b):
    i = in_state(b, "StepComplete")
    t0 = i.t
    s = i.get_state()
    for _ in range(3):
        assert i.do_step() == OK
    assert b.SetFMUstate(i.c, s) == OK
    expect_error(i, "fmi2DoStep", b.DoStep(i.c, i.t, b.step, 1), "instance is at")
    i.t = t0
    assert i.do_step() == OK
    assert b.FreeFMUstate(i.c, C.byref(s)) == OK
    i.free()


# -------------------------------------------------------------------------------------------------
# strings

def test_get_string_pointers_stay_valid_and_set_string_copies(b):
    strings = b.by_type["String"]
    i = in_state(b, "InitializationMode")
    if not strings:
        st, _ = i.get("String", [0])
        expect_error(i, "fmi2GetString", st)
        i.free()
        return
    v = strings[0]
    vr = (C.c_uint * 3)(v.valueReference, v.valueReference, v.valueReference)
    # the caller's buffer is overwritten and freed right after the call: the FMU must have copied
    buf = C.create_string_buffer(b"first value, with a % and a %s in it")
    arr = (C.c_char_p * 1)(C.cast(buf, C.c_char_p))
    assert b.SetString(i.c, vr, 1, arr) == OK
    C.memset(buf, ord("Z"), len(buf) - 1)
    del buf, arr
    out = (C.c_void_p * 3)()
    assert b.GetString(i.c, vr, 3, out) == OK
    assert len({p for p in out}) >= 1 and all(out)
    texts = [C.string_at(p) for p in out]
    assert texts == [b"first value, with a % and a %s in it"] * 3
    # still valid after further calls that are not fmi2GetString on this instance
    assert i.get("Real", [b.by_type["Real"][0].valueReference])[0] == OK
    assert b.ExitInitializationMode(i.c) == OK
    assert i.do_step() == OK
    assert [C.string_at(p) for p in out] == texts
    # long and non-UTF-8 strings are taken
    long = b"x" * 1_000_000
    j = in_state(b, "InitializationMode")
    expect_ok(j, "fmi2SetString", j.set("String", [v.valueReference], [long]))
    st, got = j.get("String", [v.valueReference])
    assert st == OK and got == [long]
    expect_ok(j, "fmi2SetString", j.set("String", [v.valueReference], [b"\xff\xfe\x80 bytes"]))
    st, got = j.get("String", [v.valueReference])
    assert st == OK and got[0] is not None
    i.free()
    j.free()


def test_percent_signs_in_messages_are_not_formats(b):
    """A refused name full of printf directives: the message arrives intact through '%s'."""
    i = in_state(b, "InitializationMode")
    cat = b"%s%s%s%n%n%x"
    expect_error(i, "fmi2SetDebugLogging", b.SetDebugLogging(i.c, 1, 1, (C.c_char_p * 1)(cat)), "%s%s%s%n%n%x")
    i.free()


# -------------------------------------------------------------------------------------------------
# instances side by side, and threads

def run_steps(i, n, outs):
    rows = []
    for _ in range(n):
        assert i.do_step() == OK, i.log
        rows.append(i.get("Real", outs)[1])
    return rows


def outputs_of(b):
    return [v.valueReference for v in b.by_type["Real"] if v.causality == "output"]


def test_two_instances_evolve_independently(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    solo_a = run_steps(b.instance("solo-a").step_complete(lively), 30, outs)
    solo_b = run_steps(b.instance("solo-b").step_complete(), 30, outs)
    a = b.instance("a").step_complete(lively)
    o = b.instance("b").step_complete()
    ra, rb = [], []
    for _ in range(30):  # interleaved
        ra += run_steps(a, 1, outs)
        rb += run_steps(o, 1, outs)
        # an error on one instance does not disturb the other, and is logged to its own env
        assert b.DoStep(o.c, -1.0, -1.0, 1) == ERROR
    assert ra == solo_a and rb == solo_b
    assert ra != rb, "the lively start values should give a different trajectory"
    assert not [e for e in a.log if e[1] >= F.WARNING], "b's errors were logged to a's environment"
    assert len([e for e in o.log if e[1] == ERROR]) == 30
    assert all(e[0] == "b" for e in o.log), "messages must carry the instance name"
    a.free()
    o.free()


def test_instance_created_on_one_thread_is_stepped_on_another(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    reference = run_steps(b.instance("ref").step_complete(lively), 20, outs)
    box = {}

    def create():
        box["i"] = b.instance("threaded").step_complete(lively)

    def step(k):
        box.setdefault("rows", []).extend(run_steps(box["i"], 10, outs))

    t = threading.Thread(target=create)
    t.start()
    t.join()
    for k in range(2):  # two different worker threads, one after the other
        t = threading.Thread(target=step, args=(k,))
        t.start()
        t.join()
    assert box["rows"] == reference
    # errors from a worker thread reach the logger too
    t = threading.Thread(target=lambda: box.update(st=b.DoStep(box["i"].c, -1.0, 1.0, 1)))
    t.start()
    t.join()
    assert box["st"] == ERROR and "fmi2DoStep" in box["i"].last_message()
    box["i"].free()  # freed on the main thread


def test_instances_stepped_concurrently_on_two_threads(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    refs = [run_steps(b.instance("r1").step_complete(lively), 200, outs),
            run_steps(b.instance("r2").step_complete(), 200, outs)]
    insts = [b.instance("c1").step_complete(lively), b.instance("c2").step_complete()]
    results = [None, None]

    def work(k):
        results[k] = run_steps(insts[k], 200, outs)

    ts = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert results == refs
    for i in insts:
        i.free()


# -------------------------------------------------------------------------------------------------
# counters (issue 19, item 9)

I32_MAX = 2**31 - 1


@pytest.mark.parametrize("angle", [1e12, 1e300])
def test_controller_edge_count_saturates_on_wild_angles(angle):
    """A shaft angle alternating between +angle and -angle crosses more Hall edges than an
    fmi2Integer holds: `edges` must climb to 2147483647 and stay there (the rotor's counters
    saturate the same way), never wrap (it read -1883435901 for +-1e12)."""
    b = binary_for("controller")
    theta = b.by_name["theta"].valueReference
    edges = b.by_name["edges"].valueReference
    i = b.instance("wild-angles").step_complete()
    seen = []
    for k in range(12):
        assert i.set("Real", [theta], [angle if k % 2 == 0 else -angle]) == OK, i.log
        assert i.do_step(0.01) == OK, i.log
        st, (n,) = i.get("Integer", [edges])
        assert st == OK, i.log
        seen.append(n)
    assert all(0 <= n <= I32_MAX for n in seen), seen
    assert seen == sorted(seen), f"the count went down: {seen}"
    assert seen[-1] == I32_MAX, seen
    i.free()
