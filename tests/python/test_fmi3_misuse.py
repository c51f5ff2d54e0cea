"""FMI 3.0 misuse suite: every fmi3 function of every packed FMU's FMI 3.0 archive, called
through bare ctypes (fmi3_ctypes.py) the way a buggy or hostile importer would call it. The FMI
2.0 half is test_fmi_misuse.py; this file mirrors it for what FMI 3.0 changed.

For each FMU: NULL instance, NULL arrays with n > 0, nValues != nValueReferences, unknown and
wrong-type value references, every exported function in every state where the co-simulation
state machine forbids it, every Model Exchange / Scheduled Execution / clock / event-mode /
configuration-mode / derivative function (none is offered), fmi3InstantiateCoSimulation with
bad arguments, fmi3DoStep with bad steps, communication points and output pointers, NaN /
infinite / out-of-range inputs, corrupt / truncated / foreign serialized states (an FMI 2.0
state of the same binary included), stale and foreign FMU-state pointers, fmi3FreeInstance(NULL),
GetString pointer validity, the independent variable `time`. Each call must return the status the
standard asks for (fmi3Error = 3, or fmi3OK where the call is legal), log an error that names the
function when there is an instance to log through, and leave the process alive. Instances are
independent of each other and of the thread that made them.

The expected behaviour is written here from the standard (the calling sequence of FMI 3.0
co-simulation, section 4.2, restricted to the states these FMUs reach: no Event Mode, no
configuration), never copied from the FMU's output. The number of fmi3 calls tried is printed
at the end.
"""
import ctypes as C
import math
import random
import struct
import threading

import pytest

import fmi3_ctypes as F
import fmi_ctypes as F2
from conftest import LIVELY, PROJECT_FMUS, Binaries, report_calls, fmu3_path, fmu_path
from fmi3_ctypes import ERROR, OK, STATES, in_state

binary_for = Binaries(F.Binary, fmu3_path)


@pytest.fixture(scope="module", autouse=True)
def _report_calls(request):
    yield from report_calls(request, binary_for, F.count_calls, "fmi3")


@pytest.fixture(params=PROJECT_FMUS)
def b(request):
    return binary_for(request.param)


def expect_error(i, function, status, *words):
    """fmi3Error, and the instance's last message is an error naming `function` (and `words`)."""
    assert status == ERROR, f"{function}: expected fmi3Error, got {status}; log {i.log}"
    assert i.log, f"{function} returned fmi3Error without a log message"
    st, cat, msg = i.log[-1]
    assert st == ERROR and cat == "logStatusError", i.log[-1]
    assert function in msg, f"message does not name {function}: {msg!r}"
    for w in words:
        assert w in msg, f"message {msg!r} lacks {w!r}"
    i.clear()


def expect_ok(i, function, status):
    assert status == OK, f"{function}: expected fmi3OK, got {status}; log {i.log}"
    assert not i.errors(), f"{function} returned OK but logged {i.errors()}"


# -------------------------------------------------------------------------------------------------
# The calling sequence (FMI 3.0 section 4.2, co-simulation without Event Mode): in which of the
# five reachable states each function may be called. fmi3Get* is allowed in every state of a
# live instance (in Instantiated for start values, in Error for debugging), fmi3Set* up to Step
# Mode, the FMU-state functions, fmi3Reset and fmi3SetDebugLogging always.

ALL = set(STATES)
SETTABLE_STATES = {"Instantiated", "InitializationMode", "StepMode"}
TYPES = list(F.VALUE_TYPES) + ["Binary"]
SEQUENCE = {
    "SetDebugLogging": ALL,
    "Reset": ALL,
    "GetFMUState": ALL, "SetFMUState": ALL, "FreeFMUState": ALL,
    "SerializedFMUStateSize": ALL, "SerializeFMUState": ALL, "DeserializeFMUState": ALL,
    "EnterInitializationMode": {"Instantiated"},
    "ExitInitializationMode": {"InitializationMode"},
    "Terminate": {"StepMode"},
    "DoStep": {"StepMode"},
    **{f"Get{t}": ALL for t in TYPES},
    **{f"Set{t}": SETTABLE_STATES for t in TYPES},
}
# Functions of an instance that these FMUs do not offer at all: Model Exchange, Scheduled
# Execution, clocks, Event Mode, configuration, dependencies, derivatives. Refused everywhere.
WITH_INSTANCE = [n[4:] for n in F.SIGNATURES
                 if n not in ("fmi3GetVersion", "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
                              "fmi3InstantiateScheduledExecution", "fmi3FreeInstance")]
UNSUPPORTED = [n for n in WITH_INSTANCE if n not in SEQUENCE]
assert len(WITH_INSTANCE) == 70
assert {"EnterEventMode", "EnterStepMode", "GetClock", "SetClock", "SetTime", "GetContinuousStates",
        "CompletedIntegratorStep", "ActivateModelPartition", "EnterConfigurationMode",
        "GetDirectionalDerivative", "GetAdjointDerivative", "GetOutputDerivatives",
        "UpdateDiscreteStates", "GetIntervalDecimal"} <= set(UNSUPPORTED)

NO_ARGS = {"ExitInitializationMode", "EnterEventMode", "Terminate", "Reset", "EnterConfigurationMode",
           "ExitConfigurationMode", "EvaluateDiscreteStates", "EnterContinuousTimeMode", "EnterStepMode"}


def call(i, name, c=None):
    """fmi3<name> on instance `c` (default: i's) with valid dummy arguments: one value
    reference (0), one-element buffers."""
    b = i.b
    c = i.c if c is None else c
    f = getattr(b, name)
    vr = (F.c_vr * 1)(0)
    d, d2 = (C.c_double * 1)(0.0), (C.c_double * 1)(0.0)
    sz, sz2 = (C.c_size_t * 1)(0), (C.c_size_t * 1)(0)
    u, u2 = (C.c_uint64 * 1)(0), (C.c_uint64 * 1)(0)
    q = (C.c_int * 1)(0)
    flags = [C.c_bool(False) for _ in range(5)]
    ptrs = (C.c_void_p * 1)()
    ty = name[3:]
    if name in NO_ARGS:
        return f(c)
    if name == "SetDebugLogging":
        return f(c, True, 1, (C.c_char_p * 1)(b"logEvents"))
    if name == "EnterInitializationMode":
        return f(c, False, 0.0, 0.0, False, 0.0)
    if name[:3] in ("Get", "Set") and ty in F.VALUE_TYPES:
        if ty == "String":
            vals = (C.c_void_p * 1)() if name[:3] == "Get" else (C.c_char_p * 1)(b"x")
        else:
            vals = (F.VALUE_TYPES[ty] * 1)()
        return f(c, vr, 1, vals, 1)
    if ty == "Binary":
        return f(c, vr, 1, sz, ptrs, 1)
    if ty == "Clock":
        return f(c, vr, 1, C.byref(flags[0]))
    if name == "GetNumberOfVariableDependencies":
        return f(c, 0, sz)
    if name == "GetVariableDependencies":
        return f(c, 0, sz, vr, sz2, q, 1)
    if name == "GetFMUState":
        return f(c, C.byref(F.c_state()))
    if name == "SetFMUState":
        return f(c, F.c_state(0x1000))
    if name == "FreeFMUState":
        return f(c, C.byref(F.c_state(0x1000)))
    if name == "SerializedFMUStateSize":
        return f(c, F.c_state(0x1000), sz)
    if name == "SerializeFMUState":
        return f(c, F.c_state(0x1000), C.create_string_buffer(64), 64)
    if name == "DeserializeFMUState":
        return f(c, C.create_string_buffer(64), 64, C.byref(F.c_state()))
    if name in ("GetDirectionalDerivative", "GetAdjointDerivative"):
        return f(c, vr, 1, vr, 1, d, 1, d2, 1)
    if name == "GetIntervalDecimal":
        return f(c, vr, 1, d, q)
    if name == "GetIntervalFraction":
        return f(c, vr, 1, u, u2, q)
    if name in ("GetShiftDecimal", "SetIntervalDecimal", "SetShiftDecimal"):
        return f(c, vr, 1, d)
    if name in ("GetShiftFraction", "SetIntervalFraction", "SetShiftFraction"):
        return f(c, vr, 1, u, u2)
    if name == "UpdateDiscreteStates":
        return f(c, *[C.byref(x) for x in flags], d)
    if name == "CompletedIntegratorStep":
        return f(c, False, C.byref(flags[0]), C.byref(flags[1]))
    if name == "SetTime":
        return f(c, 0.0)
    if name in ("SetContinuousStates", "GetContinuousStateDerivatives", "GetEventIndicators",
                "GetContinuousStates", "GetNominalsOfContinuousStates"):
        return f(c, d, 1)
    if name in ("GetNumberOfEventIndicators", "GetNumberOfContinuousStates"):
        return f(c, sz)
    if name == "GetOutputDerivatives":
        return f(c, vr, 1, (C.c_int32 * 1)(1), d, 1)
    if name == "DoStep":
        return f(c, i.t, b.step, False, *[C.byref(x) for x in flags[:3]], d)
    if name == "ActivateModelPartition":
        return f(c, 0, 0.0)
    raise KeyError(name)


def settable(v, state):
    """Whether fmi3Set* may write `v` in `state` (FMI 3.0 sections 2.3 and 4.2): before and in
    initialization a non-constant variable with initial exact or approx, or an input; in Step
    Mode an input or a tunable parameter; never the independent variable, a calculated
    parameter or a calculated output."""
    if v.causality == "independent":
        return False
    if state in ("Instantiated", "InitializationMode"):
        return v.causality == "input" or (v.variability != "constant" and v.initial in ("exact", "approx"))
    if state == "StepMode":
        return v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable")
    return False


def a_variable(b, ty, prefer=("input", "parameter")):
    for c in prefer:
        for v in b.by_type[ty]:
            if v.causality == c:
                return v
    return b.by_type[ty][0] if b.by_type[ty] else None


def typed_call(i, name, v):
    """fmi3Get<T>/fmi3Set<T> of variable `v` (its start value for a set), or of no variable
    (n = 0, NULL arrays) when v is None."""
    ty = name[3:]
    f = getattr(i.b, name)
    if v is None:
        return f(i.c, None, 0, None, 0) if ty != "Binary" else f(i.c, None, 0, None, None, 0)
    vr = (F.c_vr * 1)(v.vr)
    if name.startswith("Get"):
        out = (C.c_void_p * 1)() if ty == "String" else (F.VALUE_TYPES[ty] * 1)()
        return f(i.c, vr, 1, out, 1)
    start = v.start_value()
    if ty == "String":
        vals = (C.c_char_p * 1)((start or "").encode())
    else:
        vals = (F.VALUE_TYPES[ty] * 1)(start if start is not None else 0)
    return f(i.c, vr, 1, vals, 1)


# -------------------------------------------------------------------------------------------------
# no instance, and instantiation

def test_version(b):
    assert b.GetVersion() == b"3.0"


def test_null_instance_is_refused_by_every_function(b):
    """No instance, so nothing to log through: fmi3Error and no crash."""
    i = b.instance("null-instance")
    for name in WITH_INSTANCE:
        st = call(i, name, c=C.c_void_p(0))
        assert st == ERROR, f"fmi3{name}(NULL, ...) returned {st}"
    b.FreeInstance(None)  # legal no-op
    b.FreeInstance(C.c_void_p(0))
    # the real instance is untouched by all that and still works
    assert not i.log and not F.logs.get(0)
    i.step_mode()
    i.step()
    i.free()


def fmi2_guid(b):
    """The FMI 2.0 archive's GUID of the same FMU (a different token: its XML differs)."""
    return F.read_description(fmu_path(b.ident)).token


def test_instantiate_refuses_bad_arguments(b):
    env = F.new_env()
    log = F.logs[env]
    cases = [
        ("wrong token", dict(token="{00000000-0000-0000-0000-000000000000}"), "instantiationToken"),
        ("other case token", dict(token=b.token.upper()), "instantiationToken"),
        ("token of the FMI 2.0 twin", dict(token=fmi2_guid(b)), "instantiationToken"),
        ("NULL token", dict(token=None), "instantiationToken"),
        ("NULL instanceName", dict(name=None), "instanceName"),
        ("empty instanceName", dict(name=""), "instanceName"),
        ("eventModeUsed", dict(event_mode_used=True), "eventModeUsed"),
        ("requiredIntermediateVariables", dict(required=[0, 1]), "requiredIntermediateVariables"),
        ("nRequiredIntermediateVariables with NULL", dict(n_required=3), "requiredIntermediateVariables"),
    ]
    for what, kw, word in cases:
        log.clear()
        c = b.instantiate(env=env, **kw)
        assert not c, f"{what}: fmi3InstantiateCoSimulation must return NULL"
        assert log, f"{what}: no log message"
        st, cat, msg = log[-1]
        assert st == ERROR and "fmi3InstantiateCoSimulation" in msg and word in msg, (what, log[-1])
        # and without a logger: NULL, nothing to log through, no crash
        assert not b.instantiate(env=env, logger=False, **kw), what
    # legal: early return allowed (this FMU simply never returns early), any resource path
    # (the FMUs have no resources) or none, logging on, a long name
    for kw in (dict(early_return_allowed=True), dict(resource_path=None), dict(resource_path=b.resources),
               dict(resource_path="file:///nonexistent/%%%"), dict(logging_on=True), dict(name="x" * 10000)):
        log.clear()
        c = b.instantiate(env=env, **kw)
        assert c, (kw, log)
        assert not [e for e in log if e[0] >= F.WARNING], (kw, log)
        b.FreeInstance(c)


def test_model_exchange_and_scheduled_execution_are_not_offered(b):
    """These FMUs declare only <CoSimulation>: the other two instantiation functions return NULL
    (and crash on nothing, logger or not)."""
    env = F.new_env()
    tok = b.token.encode()
    assert not b.InstantiateModelExchange(b"me", tok, None, False, False, env, F.log_message)
    assert not b.InstantiateModelExchange(b"me", tok, None, False, True, env, F.NO_LOGGER)
    assert not b.InstantiateModelExchange(None, None, None, False, False, None, F.NO_LOGGER)
    assert not b.InstantiateScheduledExecution(b"se", tok, None, False, False, env, F.log_message,
                                               F.NO_CLOCK_UPDATE, F.NO_PREEMPTION, F.NO_PREEMPTION)
    assert not b.InstantiateScheduledExecution(None, None, None, False, False, None, F.NO_LOGGER,
                                               F.NO_CLOCK_UPDATE, F.NO_PREEMPTION, F.NO_PREEMPTION)
    # and co-simulation still instantiates after them
    c = b.instantiate(env=env)
    assert c
    b.FreeInstance(c)


def test_null_logger_is_tolerated(b):
    i = b.instance("no-logger", logger=False)
    for name in WITH_INSTANCE:  # most of these are errors in Instantiated: all log into NULL
        if name not in ("Reset", "EnterInitializationMode"):
            call(i, name)
    i.free()
    i = b.instance("no-logger", logger=False, logging_on=True)
    i.step_mode()
    assert i.do_step(-1.0).status == ERROR
    i.step()
    i.free()


# -------------------------------------------------------------------------------------------------
# calling sequence

@pytest.mark.parametrize("state", STATES)
def test_forbidden_calls_in_each_state_are_refused_and_logged(b, state):
    i = in_state(b, state)
    tried = 0
    for name, allowed in SEQUENCE.items():
        if state in allowed:
            continue
        ty = name[3:]
        st = typed_call(i, name, a_variable(b, ty)) if ty in b.by_type else call(i, name)
        expect_error(i, f"fmi3{name}", st, f"state {state}")
        tried += 1
    for name in UNSUPPORTED:
        expect_error(i, f"fmi3{name}", call(i, name))
        tried += 1
    assert tried > len(UNSUPPORTED)
    # the refusals changed nothing: the instance is still in `state` and goes on from there
    probe = "EnterInitializationMode" if state == "StepMode" else "DoStep"
    expect_error(i, f"fmi3{probe}", call(i, probe), f"state {state}")
    if state == "Instantiated":
        i.step_mode()
        i.step()
    elif state == "InitializationMode":
        assert b.ExitInitializationMode(i.c) == OK, i.log
        i.step()
    elif state == "StepMode":
        i.step()
    else:
        assert b.Reset(i.c) == OK
        i.step_mode()
        i.step()
    i.free()


@pytest.mark.parametrize("state", STATES)
def test_legal_calls_in_each_state_succeed(b, state):
    i = in_state(b, state)
    for name, allowed in SEQUENCE.items():
        ty = name[3:]
        if state not in allowed or not name.startswith(("Get", "Set")) or ty not in TYPES:
            continue
        v = a_variable(b, ty) if ty in b.by_type else None
        if v is None:
            # a type this FMU has no variable of: legal with no references, refused with one
            expect_ok(i, f"fmi3{name}", typed_call(i, name, None))
            expect_error(i, f"fmi3{name}", call(i, name), ty)
            continue
        st = typed_call(i, name, v)
        if name.startswith("Set") and not settable(v, state):
            expect_error(i, f"fmi3{name}", st, v.name, "cannot be set")
        else:
            expect_ok(i, f"fmi3{name}", st)
    # always legal: debug logging, and the FMU-state functions
    expect_ok(i, "fmi3SetDebugLogging", b.SetDebugLogging(i.c, False, 0, None))
    s = i.get_state()
    blob = i.serialize(s)
    st, s2 = i.deserialize(blob)
    expect_ok(i, "fmi3DeserializeFMUState", st)
    expect_ok(i, "fmi3SetFMUState", b.SetFMUState(i.c, s2))
    expect_ok(i, "fmi3FreeFMUState", i.free_state(s2))
    assert not s2.value, "fmi3FreeFMUState must set the pointer to NULL"
    expect_ok(i, "fmi3FreeFMUState", i.free_state(s))
    # and fmi3Reset, back to Instantiated from anywhere
    expect_ok(i, "fmi3Reset", b.Reset(i.c))
    i.step_mode()
    i.step()
    i.free()


def test_double_initialization_and_double_terminate_are_refused(b):
    i = b.instance()
    i.init()
    expect_error(i, "fmi3EnterInitializationMode", b.EnterInitializationMode(i.c, False, 0.0, 0.0, False, 0.0),
                 "InitializationMode")
    expect_error(i, "fmi3Terminate", b.Terminate(i.c), "InitializationMode")
    assert b.ExitInitializationMode(i.c) == OK
    expect_error(i, "fmi3ExitInitializationMode", b.ExitInitializationMode(i.c), "StepMode")
    expect_error(i, "fmi3EnterInitializationMode", b.EnterInitializationMode(i.c, False, 0.0, 0.0, False, 0.0),
                 "StepMode")
    assert b.Terminate(i.c) == OK
    expect_error(i, "fmi3Terminate", b.Terminate(i.c), "Terminated")
    expect_error(i, "fmi3DoStep", i.do_step().status, "Terminated")
    i.free()


def test_enter_initialization_mode_refuses_bad_times(b):
    nan, inf = float("nan"), float("inf")
    for start, stop_defined, stop in [(nan, False, 0.0), (inf, False, 0.0), (-inf, False, 0.0),
                                      (1.0, True, 0.5), (0.0, True, nan), (0.0, True, -1.0)]:
        i = b.instance()
        expect_error(i, "fmi3EnterInitializationMode",
                     b.EnterInitializationMode(i.c, False, 0.0, start, stop_defined, stop))
        # still Instantiated: a correct call follows
        expect_ok(i, "fmi3EnterInitializationMode", b.EnterInitializationMode(i.c, False, 0.0, 0.0, False, 0.0))
        i.free()
    # the tolerance is advisory: any value is accepted, and so is stop == start
    for tol in (nan, -1.0, 0.0, 1e-300):
        i = b.instance()
        expect_ok(i, "fmi3EnterInitializationMode", b.EnterInitializationMode(i.c, True, tol, 0.0, True, 0.0))
        i.free()


# -------------------------------------------------------------------------------------------------
# bad arguments

def test_null_arrays_with_nonzero_length_are_refused(b):
    i = in_state(b, "InitializationMode")
    for ty in ("Float64", "Int32", "Boolean", "String"):
        v = a_variable(b, ty) or b.table[0]
        vr = (F.c_vr * 1)(v.vr)
        get, set_ = getattr(b, "Get" + ty), getattr(b, "Set" + ty)
        ct = C.c_void_p if ty == "String" else F.VALUE_TYPES[ty]
        out = (ct * 1)()
        expect_error(i, f"fmi3Get{ty}", get(i.c, None, 1, out, 1), "NULL")
        expect_error(i, f"fmi3Get{ty}", get(i.c, vr, 1, None, 1), "NULL")
        expect_error(i, f"fmi3Get{ty}", get(i.c, None, 3, None, 3), "NULL")
        inval = (C.c_char_p * 1)(b"x") if ty == "String" else (ct * 1)()
        expect_error(i, f"fmi3Set{ty}", set_(i.c, None, 1, None, 1), "NULL")
        expect_error(i, f"fmi3Set{ty}", set_(i.c, None, 1, inval, 1), "NULL")
        expect_error(i, f"fmi3Set{ty}", set_(i.c, vr, 1, None, 1), "NULL")
        # n = 0 with NULL arrays is a legal no-op
        expect_ok(i, f"fmi3Get{ty}", get(i.c, None, 0, None, 0))
        expect_ok(i, f"fmi3Set{ty}", set_(i.c, None, 0, None, 0))
    # a NULL string inside the array of fmi3SetString
    vs = b.by_type["String"]
    vr = (F.c_vr * 1)(vs[0].vr if vs else 0)
    expect_error(i, "fmi3SetString", b.SetString(i.c, vr, 1, (C.c_char_p * 1)(None), 1), "NULL")
    # debug logging: NULL array, NULL entry, unknown category; then the declared ones are fine
    expect_error(i, "fmi3SetDebugLogging", b.SetDebugLogging(i.c, True, 2, None), "NULL")
    expect_error(i, "fmi3SetDebugLogging", b.SetDebugLogging(i.c, True, 1, (C.c_char_p * 1)(None)), "NULL")
    expect_error(i, "fmi3SetDebugLogging",
                 b.SetDebugLogging(i.c, True, 1, (C.c_char_p * 1)(b"noSuchCategory")), "noSuchCategory")
    declared = [c.get("name").encode() for c in b.md.root.find("LogCategories")]
    expect_ok(i, "fmi3SetDebugLogging",
              b.SetDebugLogging(i.c, True, len(declared), (C.c_char_p * len(declared))(*declared)))
    expect_ok(i, "fmi3SetDebugLogging", b.SetDebugLogging(i.c, False, 0, None))
    # unsupported functions with NULL everything
    expect_error(i, "fmi3GetDirectionalDerivative",
                 b.GetDirectionalDerivative(i.c, None, 5, None, 5, None, 5, None, 5))
    expect_error(i, "fmi3GetAdjointDerivative", b.GetAdjointDerivative(i.c, None, 5, None, 5, None, 5, None, 5))
    expect_error(i, "fmi3GetOutputDerivatives", b.GetOutputDerivatives(i.c, None, 5, None, None, 5))
    expect_error(i, "fmi3GetNumberOfVariableDependencies", b.GetNumberOfVariableDependencies(i.c, 0, None))
    expect_error(i, "fmi3GetBinary", b.GetBinary(i.c, None, 5, None, None, 5), "NULL")
    expect_error(i, "fmi3SetBinary", b.SetBinary(i.c, None, 5, None, None, 5), "NULL")
    assert b.ExitInitializationMode(i.c) == OK
    i.step()
    i.free()


def test_n_values_must_equal_n_value_references(b):
    """Every variable is a scalar: nValues counts one value per reference. A mismatch is
    refused naming nValues, and nothing is written."""
    i = in_state(b, "StepMode")
    for ty in ("Float64", "Int32", "Boolean", "String"):
        vrs = [v.vr for v in b.by_type[ty]][:2]
        if not vrs:
            continue
        sentinel = {"Float64": -12345.5, "Int32": -12345, "Boolean": True, "String": None}[ty]
        for nv in (len(vrs) - 1, len(vrs) + 1, len(vrs) + 1000, 0):
            st, out = i.get(ty, vrs, sentinel=sentinel, n_values=nv)
            expect_error(i, f"fmi3Get{ty}", st, "nValues")
            if ty != "String":
                assert out == [sentinel] * len(vrs), f"fmi3Get{ty} wrote values before refusing"
        # n = 0 references but nValues = 1
        st, _ = i.get(ty, [], n_values=1)
        expect_error(i, f"fmi3Get{ty}", st, "nValues")
        ins = [v for v in b.by_type[ty] if v.causality == "input"][:2]
        if ins:
            vals = [v.start_value() for v in ins]
            expect_error(i, f"fmi3Set{ty}", i.set(ty, [v.vr for v in ins], vals, n_values=len(ins) + 1), "nValues")
            expect_error(i, f"fmi3Set{ty}", i.set(ty, [v.vr for v in ins], vals, n_values=len(ins) - 1), "nValues")
    i.step()
    i.free()


def test_unknown_value_references_are_refused_before_anything_is_written(b):
    i = in_state(b, "StepMode")
    # the table and time take 0 .. len(vars) - 1: anything from len(vars) on is unknown
    unknown = [len(b.vars), len(b.vars) + 1000, 2**31 - 1, 2**31, 2**32 - 1]
    for ty in ("Float64", "Int32", "Boolean", "String"):
        good = [v.vr for v in b.by_type[ty]][:3]
        for bad in unknown:
            for vrs in ([bad], good + [bad], [bad] + good):
                sentinel = {"Float64": -12345.5, "Int32": -12345, "Boolean": True, "String": None}[ty]
                st, out = i.get(ty, vrs, sentinel=sentinel)
                expect_error(i, f"fmi3Get{ty}", st, str(bad))
                if ty == "String":
                    assert out == [None] * len(vrs), "fmi3GetString wrote values before refusing"
                else:
                    assert out == [sentinel] * len(vrs), f"fmi3Get{ty} wrote values before refusing"
            inputs = [v for v in b.by_type[ty] if v.causality == "input"][:3]
            for vs in ([], inputs):
                vrs = [v.vr for v in vs] + [bad]
                vals = [v.start_value() for v in vs] + [{"Float64": 0.0, "Int32": 0, "Boolean": False,
                                                          "String": "x"}[ty]]
                expect_error(i, f"fmi3Set{ty}", i.set(ty, vrs, vals), str(bad))
    # a refused set writes nothing, not even the valid references before the bad one
    ins = [v for v in b.by_type["Float64"] if v.causality == "input"][:3]
    vrs = [v.vr for v in ins]
    st, before = i.get("Float64", vrs)
    assert st == OK
    expect_error(i, "fmi3SetFloat64", i.set("Float64", vrs + [len(b.vars)], [x + 0.5 for x in before] + [0.0]))
    assert i.get("Float64", vrs) == (OK, before), "fmi3SetFloat64 wrote values before refusing"
    i.step()
    i.free()


def test_wrong_type_value_references_are_refused(b):
    i = in_state(b, "InitializationMode")
    for ty in ("Float64", "Int32", "Boolean", "String"):
        for v in b.vars:
            if v.type == ty:
                continue
            st, _ = i.get(ty, [v.vr])
            expect_error(i, f"fmi3Get{ty}", st, v.name)
            val = {"Float64": [0.0], "Int32": [0], "Boolean": [False], "String": ["x"]}[ty]
            expect_error(i, f"fmi3Set{ty}", i.set(ty, [v.vr], val), v.name)
    # the types these FMUs have no variable of refuse every reference, naming the type
    for ty in ("Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64"):
        for v in (b.table[0], b.table[-1], b.by_name["time"]):
            st, _ = i.get(ty, [v.vr])
            expect_error(i, f"fmi3Get{ty}", st, ty)
            expect_error(i, f"fmi3Set{ty}", i.set(ty, [v.vr], [0]), ty)
    i.free()


def test_outputs_and_calculated_parameters_cannot_be_set(b):
    for state in ("Instantiated", "InitializationMode", "StepMode"):
        i = in_state(b, state)
        tried = 0
        for v in b.vars:
            if settable(v, state):
                continue
            val = {"Float64": [0.0], "Int32": [0], "Boolean": [False], "String": ["x"]}[v.type]
            expect_error(i, f"fmi3Set{v.type}", i.set(v.type, [v.vr], val),
                         "time" if v.causality == "independent" else v.name)
            tried += 1
        assert tried > 0
        i.free()


def settables(b, state, ty="Float64"):
    return [v for v in b.by_type[ty] if settable(v, state)]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), -0.0 * float("nan")])
def test_nan_and_infinite_reals_are_refused_and_leave_the_value(b, bad):
    """Every settable Float64: parameters and inputs before and in initialization, inputs
    between steps."""
    tried = 0
    for state in ("Instantiated", "InitializationMode", "StepMode"):
        i = in_state(b, state)
        for v in settables(b, state):
            st, before = i.get("Float64", [v.vr])
            assert st == OK
            expect_error(i, "fmi3SetFloat64", i.set("Float64", [v.vr], [bad]), v.name)
            st, after = i.get("Float64", [v.vr])
            assert st == OK and after == before, f"{v.name} changed to {after} by a refused set"
            tried += 1
        if state == "Instantiated":
            i.step_mode()
        elif state == "InitializationMode":
            assert b.ExitInitializationMode(i.c) == OK, i.log
        i.step()
        i.free()
    assert tried > 0


def out_of_range(v):
    """Values just outside v's declared [min, max] (as a Python number of its type)."""
    bad = []
    if v.type == "Float64":
        if v.min is not None:
            lo = float(v.min)
            bad.append(lo - max(abs(lo), 1.0))
            bad.append(math.nextafter(lo, -math.inf) if lo != 0 else -5e-324)
        if v.max is not None:
            hi = float(v.max)
            bad.append(hi + max(abs(hi), 1.0))
            bad.append(math.nextafter(hi, math.inf))
    elif v.type == "Int32":
        if v.min is not None and int(v.min) > -2**31:
            bad += [int(v.min) - 1, -2**31]
        if v.max is not None and int(v.max) < 2**31 - 1:
            bad += [int(v.max) + 1, 2**31 - 1]
    return bad


def test_out_of_range_values_are_refused_naming_the_variable(b):
    """A value outside the declared min/max of a parameter or input is refused, naming the
    variable, and the variable keeps its value."""
    tried = 0
    for state in ("InitializationMode", "StepMode"):
        i = in_state(b, state)
        for ty in ("Float64", "Int32"):
            for v in settables(b, state, ty):
                for bad in out_of_range(v):
                    st, before = i.get(ty, [v.vr])
                    expect_error(i, f"fmi3Set{ty}", i.set(ty, [v.vr], [bad]), v.name)
                    assert i.get(ty, [v.vr]) == (OK, before), f"{v.name} changed by a refused {bad}"
                    tried += 1
        if state == "InitializationMode":
            assert b.ExitInitializationMode(i.c) == OK, i.log
        i.step()
        i.free()
    assert tried > 0


# -------------------------------------------------------------------------------------------------
# the independent variable

def test_time_is_the_independent_variable(b):
    """FMI 3.0 makes every FMU declare its independent variable. Here it is `time`, a Float64
    with the value reference one past the table's (len(ModelVariables) - 1): fmi3GetFloat64 of
    it is the current communication point, in every state; it is never settable."""
    t = b.by_name["time"]
    assert t.vr == b.time_vr == len(b.vars) - 1
    assert t.type == "Float64" and t.causality == "independent" and t.variability == "continuous"
    assert t.start is None and t.initial is None, "an independent variable has no start or initial"
    assert sorted(v.vr for v in b.table) == list(range(len(b.vars) - 1))
    start, h = 0.25, b.step
    i = b.instance("time")
    i.init(start=start)
    assert i.time() == start
    assert b.ExitInitializationMode(i.c) == OK
    expected = start
    variable = b.md.cs.get("canHandleVariableCommunicationStepSize") == "true"
    for k in range(5):
        hk = h * (1 + k) if variable else h
        i.step(hk)
        expected = expected + hk
        assert i.time() == expected
    # mixed with other references, each gets its own value
    x = b.by_type["Float64"][0]
    st, (a, tt, a2) = i.get("Float64", [x.vr, t.vr, x.vr])
    assert st == OK and tt == expected and a == a2
    # refused to set, in every state where sets are allowed, naming it
    for val in (0.0, expected, float("nan")):
        expect_error(i, "fmi3SetFloat64", i.set("Float64", [t.vr], [val]), "time")
    assert i.time() == expected
    # an FMU state carries it
    s = i.get_state()
    i.step()
    assert b.SetFMUState(i.c, s) == OK and i.time() == expected
    assert i.free_state(s) == OK
    # Terminated keeps it readable; Reset goes back to a fresh instance
    assert b.Terminate(i.c) == OK
    assert i.time() == expected
    expect_error(i, "fmi3SetFloat64", i.set("Float64", [t.vr], [0.0]), "Terminated")
    assert b.Reset(i.c) == OK
    i.init(start=-3.5)
    assert i.time() == -3.5
    expect_error(i, "fmi3SetFloat64", i.set("Float64", [t.vr], [0.0]), "time")
    # not of another type
    for ty in ("Int32", "Boolean", "String"):
        st, _ = i.get(ty, [t.vr])
        expect_error(i, f"fmi3Get{ty}", st, "time")
    i.free()


# -------------------------------------------------------------------------------------------------
# fmi3DoStep

def test_do_step_outputs_say_no_event_no_termination_no_early_return(b):
    """The FMU has no events and never returns early: eventHandlingNeeded, terminateSimulation
    and earlyReturn are false after every step, and lastSuccessfulTime is t + h. The outputs are
    pre-set to true / NaN so that the FMU must write them."""
    i = in_state(b, "StepMode")
    for no_prior in (True, False):
        for h in (b.step, b.step / 3, b.step * 7):
            t = i.t
            r = i.do_step(h, no_set_prior=no_prior)
            assert r.status == OK, (r, i.log)
            assert (r.event_handling_needed, r.terminate_simulation, r.early_return) == (False, False, False), r
            assert r.last_successful_time == t + h, r
    # early return allowed at instantiation changes nothing of that
    j = b.instance("early", early_return_allowed=True)
    j.step_mode()
    r = j.step()
    assert not r.early_return and r.last_successful_time == b.step
    i.free()
    j.free()


def test_do_step_refuses_bad_steps_and_communication_points(b):
    i = in_state(b, "StepMode")
    t, h = i.t, b.step
    nan, inf = float("nan"), float("inf")
    bad = [
        (t, -h), (t, 0.0), (t, -0.0), (t, nan), (t, inf), (t, -inf), (t, -1e300), (t, -5e-324),
        (nan, h), (inf, h), (-inf, h),
        (t + 1.0, h), (t - h, h), (t + 1e-6, h), (0.0 if t > 0 else 1.0, h), (-1.0, h), (t * (1 + 1e-6), h),
    ]
    for tc, hc in bad:
        r = i.do_step(hc, t=tc)
        expect_error(i, "fmi3DoStep", r.status, "fmi3DoStep")
    # none of these changed the instance: the time is where it was, and a correct step follows
    assert i.time() == t
    i.step()
    # a master's accumulated rounding is tolerated; the FMU lands on the point it was given + h
    t2 = i.t * (1 + 1e-12)
    r = i.do_step(h, t=t2)
    expect_ok(i, "fmi3DoStep", r.status)
    assert r.last_successful_time == t2 + h
    i.free()


def test_do_step_refuses_null_output_pointers(b):
    """The standard gives the four outputs of fmi3DoStep no NULL: refused, nothing happens."""
    i = in_state(b, "StepMode")
    t = i.t
    for k in range(4):
        bools = [C.c_bool(True) for _ in range(3)]
        last = C.c_double(-1.0)
        ptrs = [C.byref(x) for x in bools] + [C.byref(last)]
        ptrs[k] = None
        expect_error(i, "fmi3DoStep", b.DoStep(i.c, t, b.step, False, *ptrs), "NULL")
    expect_error(i, "fmi3DoStep", b.DoStep(i.c, t, b.step, False, None, None, None, None), "NULL")
    assert i.time() == t
    i.step()
    i.free()


def test_do_step_honours_the_stop_time(b):
    i = b.instance()
    i.step_mode(stop=b.stop)
    expect_error(i, "fmi3DoStep", i.do_step(b.stop * 2).status, "stop time")
    expect_error(i, "fmi3DoStep", i.do_step(1e300).status, "stop time")
    # exactly to the stop time is fine
    r = i.do_step(b.stop)
    expect_ok(i, "fmi3DoStep", r.status)
    assert r.last_successful_time == b.stop
    expect_error(i, "fmi3DoStep", i.do_step().status, "stop time")
    i.free()


def test_do_step_with_a_tiny_step_is_legal(b):
    i = in_state(b, "StepMode")
    t = i.t
    r = i.do_step(1e-12)
    expect_ok(i, "fmi3DoStep", r.status)
    assert r.last_successful_time == t + 1e-12
    i.free()


def test_a_failing_step_leaves_the_instance_in_error_and_a_state_brings_it_back():
    """A rotor step that needs more internal steps than max_steps allows fails with fmi3Error
    (the model's own error, not a misuse). Then, as the standard says of fmi3Error: getters for
    debugging only, no step and no set; fmi3SetFMUState of an earlier state or fmi3Reset
    continues."""
    b = binary_for("rotor")
    i = b.instance("fail")
    i.step_mode({**LIVELY["rotor"], "max_steps": 1})
    s = i.get_state()
    r = i.do_step(0.5)
    expect_error(i, "fmi3DoStep", r.status)
    expect_error(i, "fmi3DoStep", i.do_step().status, "state Error")
    expect_error(i, "fmi3SetFloat64", i.set("Float64", [b.by_name["drive.torque"].vr], [0.0]), "state Error")
    expect_error(i, "fmi3Terminate", b.Terminate(i.c), "state Error")
    st, _ = i.get("Float64", [b.by_name["x"].vr, b.time_vr])
    expect_ok(i, "fmi3GetFloat64", st)
    # back to the state before the failed step: a small step goes
    assert b.SetFMUState(i.c, s) == OK
    assert i.time() == 0.0
    i.t = 0.0
    r = i.step(1e-6)
    assert r.last_successful_time == 1e-6
    assert i.free_state(s) == OK
    i.free()


# -------------------------------------------------------------------------------------------------
# serialized FMU states

def valid_blob(b):
    i = b.instance("blob")
    i.step_mode(LIVELY.get(b.ident))
    for _ in range(3):
        i.step()
    s = i.get_state()
    return i, s, i.serialize(s)


def refused_blob(i, blob, *words):
    st, s = i.deserialize(blob)
    expect_error(i, "fmi3DeserializeFMUState", st, *words)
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
    assert b.SetFMUState(i.c, s2) == OK
    i.free()


def test_bit_flipped_serialized_states_are_refused(b):
    i, s, blob = valid_blob(b)
    header = 28 + len(b.token)
    rng = random.Random(9)
    for k in range(len(blob)):
        for bit in (range(8) if k < header else [rng.randrange(8)]):
            bad = bytearray(blob)
            bad[k] ^= 1 << bit
            refused_blob(i, bytes(bad))
    i.free()


def test_random_and_malformed_serialized_states_are_refused(b):
    i, s, blob = valid_blob(b)
    magic, version, token, payload = F.parse_blob(blob)
    assert magic == F.MAGIC3 and token == b.token.encode()
    rng = random.Random(2024)
    for n in list(range(1, 40)) + [rng.randrange(40, 5000) for _ in range(60)]:
        refused_blob(i, bytes(rng.randrange(256) for _ in range(n)))
    for _ in range(30):  # random bytes behind a valid header
        refused_blob(i, blob[:28 + len(token)] + bytes(rng.randrange(256) for _ in range(len(payload) + 8)))
    refused_blob(i, blob + b"\0", "trailing")
    refused_blob(i, blob + blob, "trailing")
    # well-formed, correctly checksummed, but wrong
    refused_blob(i, F.build_blob(b"FMI3RSSX", version, token, payload), "magic")
    refused_blob(i, F.build_blob(F.MAGIC2, version, token, payload), "magic")
    refused_blob(i, F.build_blob(magic, (version[0] + 1, version[1]), token, payload), "version")
    refused_blob(i, F.build_blob(magic, (0xFFFFFFFF, version[1]), token, payload), "version")
    refused_blob(i, F.build_blob(magic, (version[0], version[1] + 1), token, payload), "state version")
    other_token = token[:-2] + (b"1}" if token[-2:-1] == b"0" else b"0}")
    refused_blob(i, F.build_blob(magic, version, other_token, payload), "GUID")
    refused_blob(i, F.build_blob(magic, version, b"", payload), "GUID")
    refused_blob(i, F.build_blob(magic, version, token, payload, plen=2**64 - 1))
    refused_blob(i, F.build_blob(magic, version, token, payload, plen=len(payload) + 1))
    refused_blob(i, F.build_blob(magic, version, token, payload[: len(payload) // 2]), "decode")
    refused_blob(i, F.build_blob(magic, version, token, b""), "decode")
    refused_blob(i, F.build_blob(magic, version, token, b"\xff" * len(payload)), "decode")
    # a token length field pointing far beyond the blob
    bad = bytearray(blob)
    bad[16:20] = struct.pack("<I", 0xFFFFFFFF)
    refused_blob(i, bytes(bad), "truncated")
    # deserializing over an existing state with a bad blob leaves that state intact
    st, s2 = i.deserialize(blob[:-1], into=F.c_state(s.value))
    expect_error(i, "fmi3DeserializeFMUState", st)
    assert s2.value == s.value
    assert b.SetFMUState(i.c, s) == OK
    i.t = i.time()
    i.step()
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


def fmi2_state_of(name):
    """A serialized FMI 2.0 state of project FMU `name` (its FMI 2.0 archive: the same binary,
    loaded from the other archive), after a few lively steps."""
    b2 = F2.Binary(fmu_path(name), tag="-twin")
    try:
        j = b2.instance("twin")
        j.step_complete(LIVELY.get(name))
        for _ in range(3):
            assert j.do_step() == OK, j.log
        blob = j.serialize(j.get_state())
        j.free()
        return blob
    finally:
        b2.close()


def test_an_fmi2_state_of_the_same_fmu_is_refused_and_the_reverse(b):
    """One binary serves both versions, and both blobs have the same layout: the magic (and the
    token) keep an FMI 2.0 state out of fmi3DeserializeFMUState and an FMI 3.0 state out of
    fmi2DeSerializeFMUstate."""
    i, s, blob3 = valid_blob(b)
    blob2 = fmi2_state_of(b.ident)
    refused_blob(i, blob2, "magic")
    # even with the FMI 3.0 magic framed around it, the FMI 2.0 token gives it away
    _, v2, guid2, payload2 = F.parse_blob(blob2)
    refused_blob(i, F.build_blob(F.MAGIC3, v2, guid2, payload2), "GUID")
    # the reverse
    b2 = F2.Binary(fmu_path(b.ident), tag="-reverse")
    try:
        j = b2.instance("reverse")
        j.step_complete()
        st, s2 = j.deserialize(blob3)
        assert st == ERROR and not s2.value
        assert "fmi2DeSerializeFMUstate" in j.last_message() and "magic" in j.last_message(), j.log
        _, v3, tok3, payload3 = F.parse_blob(blob3)
        st, s2 = j.deserialize(F.build_blob(F.MAGIC2, v3, tok3, payload3))
        assert st == ERROR and not s2.value and "GUID" in j.last_message(), j.log
        assert j.do_step() == OK
        j.free()
    finally:
        b2.close()
    i.free()


# -------------------------------------------------------------------------------------------------
# FMU-state pointers

def test_null_pointers_to_state_functions_are_refused(b):
    i = in_state(b, "StepMode")
    s = i.get_state()
    size = C.c_size_t()
    expect_error(i, "fmi3GetFMUState", b.GetFMUState(i.c, None), "NULL")
    expect_error(i, "fmi3SetFMUState", b.SetFMUState(i.c, None))
    expect_error(i, "fmi3SerializedFMUStateSize", b.SerializedFMUStateSize(i.c, s, None), "NULL")
    expect_error(i, "fmi3SerializedFMUStateSize", b.SerializedFMUStateSize(i.c, None, C.byref(size)))
    assert b.SerializedFMUStateSize(i.c, s, C.byref(size)) == OK and size.value > 0
    expect_error(i, "fmi3SerializeFMUState", b.SerializeFMUState(i.c, s, None, size.value), "NULL")
    expect_error(i, "fmi3SerializeFMUState",
                 b.SerializeFMUState(i.c, None, C.create_string_buffer(size.value), size.value))
    small = C.create_string_buffer(size.value)
    expect_error(i, "fmi3SerializeFMUState", b.SerializeFMUState(i.c, s, small, size.value - 1), "too small")
    expect_error(i, "fmi3SerializeFMUState", b.SerializeFMUState(i.c, s, small, 0), "too small")
    big = C.create_string_buffer(size.value + 100)  # a bigger buffer than needed is fine
    expect_ok(i, "fmi3SerializeFMUState", b.SerializeFMUState(i.c, s, big, size.value + 100))
    new = F.c_state()
    expect_error(i, "fmi3DeserializeFMUState", b.DeserializeFMUState(i.c, None, size.value, C.byref(new)), "NULL")
    expect_error(i, "fmi3DeserializeFMUState", b.DeserializeFMUState(i.c, big, size.value, None), "NULL")
    assert not new.value
    # freeing nothing is legal
    expect_ok(i, "fmi3FreeFMUState", b.FreeFMUState(i.c, None))
    expect_ok(i, "fmi3FreeFMUState", b.FreeFMUState(i.c, C.byref(F.c_state())))
    expect_ok(i, "fmi3FreeFMUState", i.free_state(s))
    i.free()


def test_double_free_and_use_after_free_of_an_fmu_state_are_refused(b):
    i = in_state(b, "StepMode")
    s = i.get_state()
    stale = F.c_state(s.value)
    assert i.free_state(s) == OK
    assert s.value is None
    size = C.c_size_t()
    expect_error(i, "fmi3FreeFMUState", i.free_state(F.c_state(stale.value)), "freed")
    expect_error(i, "fmi3SetFMUState", b.SetFMUState(i.c, stale), "freed")
    expect_error(i, "fmi3SerializedFMUStateSize", b.SerializedFMUStateSize(i.c, stale, C.byref(size)), "freed")
    expect_error(i, "fmi3SerializeFMUState", b.SerializeFMUState(i.c, stale, C.create_string_buffer(8192), 8192),
                 "freed")
    into = F.c_state(stale.value)
    expect_error(i, "fmi3GetFMUState", b.GetFMUState(i.c, C.byref(into)), "freed")
    assert into.value == stale.value, "a refused fmi3GetFMUState must not change *FMUState"
    s2 = i.get_state()
    blob = i.serialize(s2)
    if stale.value != s2.value:  # (the allocator may legitimately hand the same address out again)
        st, _ = i.deserialize(blob, into=F.c_state(stale.value))
        expect_error(i, "fmi3DeserializeFMUState", st, "freed")
    # garbage pointers, and the instance pointer itself used as a state
    for p in (0x1, 0xdeadbeef, 0x7fffffffffff, C.addressof(size), i.c):
        expect_error(i, "fmi3SetFMUState", b.SetFMUState(i.c, C.c_void_p(p)))
        expect_error(i, "fmi3FreeFMUState", i.free_state(F.c_state(p)))
        expect_error(i, "fmi3SerializedFMUStateSize", b.SerializedFMUStateSize(i.c, C.c_void_p(p), C.byref(size)))
    i.step()
    i.free()


def test_fmu_state_of_another_instance_is_refused(b):
    a = in_state(b, "StepMode")
    o = in_state(b, "StepMode")
    s = a.get_state()
    size = C.c_size_t()
    expect_error(o, "fmi3SetFMUState", b.SetFMUState(o.c, s), "not created by this instance")
    expect_error(o, "fmi3FreeFMUState", o.free_state(F.c_state(s.value)), "not created")
    expect_error(o, "fmi3SerializedFMUStateSize", b.SerializedFMUStateSize(o.c, s, C.byref(size)), "not created")
    expect_error(o, "fmi3GetFMUState", b.GetFMUState(o.c, C.byref(F.c_state(s.value))), "not created")
    # the owner still has it
    assert b.SetFMUState(a.c, s) == OK
    assert a.free_state(s) == OK
    # and a state of another FMU's instance
    other = binary_for(next(n for n in PROJECT_FMUS if n != b.ident))
    x = in_state(other, "StepMode")
    xs = x.get_state()
    expect_error(o, "fmi3SetFMUState", b.SetFMUState(o.c, xs), "not created")
    assert x.free_state(xs) == OK
    x.free()
    # freeing an instance frees its states: a state of a freed instance is refused by a live one
    d = in_state(b, "StepMode")
    ds = d.get_state()
    d.free()
    expect_error(o, "fmi3SetFMUState", b.SetFMUState(o.c, ds))
    o.step()
    a.free()
    o.free()


def test_restoring_a_state_restores_the_time(b):
    i = in_state(b, "StepMode")
    t0 = i.t
    s = i.get_state()
    for _ in range(3):
        i.step()
    assert b.SetFMUState(i.c, s) == OK
    assert i.time() == t0
    expect_error(i, "fmi3DoStep", i.do_step().status, "instance is at")
    i.t = t0
    r = i.step()
    assert r.last_successful_time == t0 + b.step
    assert i.free_state(s) == OK
    i.free()


# -------------------------------------------------------------------------------------------------
# strings

def test_get_string_pointers_stay_valid_and_set_string_copies(b):
    strings = b.by_type["String"]
    i = in_state(b, "InitializationMode")
    if not strings:
        st, _ = i.get("String", [0])
        expect_error(i, "fmi3GetString", st)
        i.free()
        return
    v = strings[0]
    st, (start,) = i.get("String", [v.vr])
    assert st == OK and start == v.start.encode(), "the binary's start value is the XML's"
    # the caller's buffer is overwritten and freed right after the call: the FMU must have copied
    text = b"first value, with a % and a %s in it"
    buf = C.create_string_buffer(text)
    arr = (C.c_char_p * 1)(C.cast(buf, C.c_char_p))
    assert b.SetString(i.c, (F.c_vr * 1)(v.vr), 1, arr, 1) == OK
    C.memset(buf, ord("Z"), len(buf) - 1)
    del buf, arr
    out = (C.c_void_p * 3)()
    assert b.GetString(i.c, (F.c_vr * 3)(v.vr, v.vr, v.vr), 3, out, 3) == OK
    assert all(out)
    assert [C.string_at(p) for p in out] == [text] * 3
    # the glue keeps them until the next fmi3GetString of the instance (the standard asks for
    # less: until the next call), so a few other calls leave them intact
    assert i.get("Float64", [b.by_type["Float64"][0].vr])[0] == OK
    assert b.ExitInitializationMode(i.c) == OK
    i.step()
    assert [C.string_at(p) for p in out] == [text] * 3
    # long and non-UTF-8 strings are taken
    long = b"x" * 1_000_000
    j = in_state(b, "InitializationMode")
    expect_ok(j, "fmi3SetString", j.set("String", [v.vr], [long]))
    st, got = j.get("String", [v.vr])
    assert st == OK and got == [long]
    expect_ok(j, "fmi3SetString", j.set("String", [v.vr], [b"\xff\xfe\x80 bytes"]))
    st, got = j.get("String", [v.vr])
    assert st == OK and got[0] is not None
    i.free()
    j.free()


def test_debug_logging_switches_the_ok_level_messages_and_uses_declared_categories(b):
    """Errors always reach the logger (they explain a status); OK-level messages only with
    debug logging on, by fmi3SetDebugLogging or loggingOn at instantiation. Every message has a
    category the XML declares in <LogCategories>."""
    declared = {c.get("name") for c in b.md.root.find("LogCategories")}

    def lifecycle(i):
        i.init(LIVELY[b.ident])
        assert b.ExitInitializationMode(i.c) == OK
        i.step()
        assert i.do_step(-1.0).status == ERROR
        return [e for e in i.log if e[0] == OK]

    quiet = b.instance("quiet")
    assert lifecycle(quiet) == [], "OK-level messages without debug logging"
    loud = b.instance("loud")
    expect_ok(loud, "fmi3SetDebugLogging", b.SetDebugLogging(loud.c, True, 0, None))
    ok_messages = lifecycle(loud)
    assert ok_messages, "debug logging on, but no OK-level message came"
    born_loud = b.instance("born-loud", logging_on=True)
    assert lifecycle(born_loud), "loggingOn at instantiation, but no OK-level message came"
    # switched off again for one category: that category goes quiet
    cats = {e[1] for e in ok_messages}
    off = b.instance("off", logging_on=True)
    arr = (C.c_char_p * len(cats))(*[c.encode() for c in cats])
    expect_ok(off, "fmi3SetDebugLogging", b.SetDebugLogging(off.c, False, len(cats), arr))
    assert lifecycle(off) == []
    for i in (quiet, loud, born_loud, off):
        assert {e[1] for e in i.log} <= declared, (i.log, declared)
        assert [e for e in i.log if e[0] == ERROR], "the refused step was not logged"
        assert all(0 <= e[0] <= 4 for e in i.log)
        i.free()


def test_percent_signs_in_messages_are_not_formats(b):
    """A refused category full of printf directives arrives intact: FMI 3.0's logger takes a
    finished message, which must not be used as a format anywhere on the way."""
    i = in_state(b, "InitializationMode")
    cat = b"%s%s%s%n%n%x"
    expect_error(i, "fmi3SetDebugLogging", b.SetDebugLogging(i.c, True, 1, (C.c_char_p * 1)(cat)), "%s%s%s%n%n%x")
    i.free()


# -------------------------------------------------------------------------------------------------
# instances side by side, and threads

def outputs_of(b):
    return [v.vr for v in b.by_type["Float64"] if v.causality == "output"]


def run_steps(i, n, outs):
    rows = []
    for _ in range(n):
        i.step()
        st, vals = i.get("Float64", outs)
        assert st == OK, i.log
        rows.append(vals)
    return rows


def test_two_instances_evolve_independently(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    solo_a = run_steps(b.instance("solo-a").step_mode(lively), 30, outs)
    solo_b = run_steps(b.instance("solo-b").step_mode(), 30, outs)
    a = b.instance("a").step_mode(lively)
    o = b.instance("b").step_mode()
    ra, rb = [], []
    for _ in range(30):  # interleaved
        ra += run_steps(a, 1, outs)
        rb += run_steps(o, 1, outs)
        # an error on one instance does not disturb the other, and is logged to its own env
        assert o.do_step(-1.0).status == ERROR
    assert ra == solo_a and rb == solo_b
    assert ra != rb, "the lively start values should give a different trajectory"
    assert not a.errors(), "b's errors were logged to a's environment"
    assert len([e for e in o.log if e[0] == ERROR]) == 30
    a.free()
    o.free()


def test_many_instances_in_one_process_each_equal_a_lone_run():
    """50 FMI 3.0 rotor instances, each with its own start values, stepped interleaved (and
    freed in a shuffled order): each trajectory equals the same instance run alone, bit for
    bit."""
    b = binary_for("rotor")
    outs = outputs_of(b)
    n, steps = 50, 12

    def values(k):
        return {**LIVELY["rotor"], "vx0": 0.05 * (1 + k / n), "omega0": 6.0 + k}

    alone = []
    for k in range(n):
        i = b.instance(f"alone{k}").step_mode(values(k))
        alone.append(run_steps(i, steps, outs))
        i.free()
    insts = [b.instance(f"many{k}").step_mode(values(k)) for k in range(n)]
    rows = [[] for _ in range(n)]
    for _ in range(steps):
        for k, i in enumerate(insts):
            rows[k] += run_steps(i, 1, outs)
    assert rows == alone
    assert len({repr(r[-1]) for r in rows}) == n, "every instance should have its own trajectory"
    for k in random.Random(5).sample(range(n), n):
        assert not insts[k].errors()
        insts[k].free()


def test_instance_created_on_one_thread_is_stepped_on_another(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    reference = run_steps(b.instance("ref").step_mode(lively), 20, outs)
    box = {}

    def create():
        box["i"] = b.instance("threaded").step_mode(lively)

    def step():
        box.setdefault("rows", []).extend(run_steps(box["i"], 10, outs))

    t = threading.Thread(target=create)
    t.start()
    t.join()
    for _ in range(2):  # two different worker threads, one after the other
        t = threading.Thread(target=step)
        t.start()
        t.join()
    assert box["rows"] == reference
    # errors from a worker thread reach the logger too
    t = threading.Thread(target=lambda: box.update(r=box["i"].do_step(1.0, t=-1.0)))
    t.start()
    t.join()
    assert box["r"].status == ERROR and "fmi3DoStep" in box["i"].last_message()
    box["i"].free()  # freed on the main thread


def test_instances_stepped_concurrently_on_two_threads(b):
    outs = outputs_of(b)
    lively = LIVELY[b.ident]
    refs = [run_steps(b.instance("r1").step_mode(lively), 200, outs),
            run_steps(b.instance("r2").step_mode(), 200, outs)]
    insts = [b.instance("c1").step_mode(lively), b.instance("c2").step_mode()]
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


def test_a_boolean_byte_other_than_0_or_1_is_true():
    """C99 bool holds 0 or 1, but a buggy or hostile caller can pass any byte (fmi3Boolean is
    read as a byte, never as a Rust bool, which could not hold it): 2 and 255 set dahlquist's
    `frozen` input, which then holds x over a step, and it reads back as 1."""
    b = binary_for("dahlquist")
    vr = b.by_name["frozen"].vr
    for byte in (2, 255):
        i = b.instance("bytes").step_mode({"k": 3.0, "u": 1.0})
        raw = (C.c_uint8 * 1)(byte)
        refs = (F.c_vr * 1)(vr)
        st = b.SetBoolean(i.c, refs, 1, C.cast(raw, C.POINTER(C.c_bool)), 1)
        assert st == OK, i.log
        (st, (x0,)) = i.get("Float64", [b.by_name["x"].vr])
        i.step()
        (st, (x1,)) = i.get("Float64", [b.by_name["x"].vr])
        assert x1 == x0, f"frozen = {byte} did not hold x: {x0} -> {x1}"
        out = (C.c_uint8 * 1)(7)
        assert b.GetBoolean(i.c, refs, 1, C.cast(out, C.POINTER(C.c_bool)), 1) == OK
        assert out[0] == 1
        i.free()
