"""A bare ctypes binding of the 75 FMI 3.0 functions of one packed FMU (fmi3FunctionTypes.h),
with a logger that records what the FMU says, for the FMI 3.0 misuse, state and memory suites.

The FMI 2.0 twin is fmi_ctypes.py. As there, nothing goes through fmpy's wrappers: calls reach
the binary exactly as a hostile or buggy importer would make them (NULL pointers, stale states,
out-of-sequence calls), and every call is counted (`count_calls`).

Differences from FMI 2.0 that shape this file:
- the logger is not variadic: `void (*)(fmi3InstanceEnvironment, fmi3Status, fmi3String
  category, fmi3String message)`, the FMU formats the message itself;
- fmi3Boolean is C99 `bool` (one byte, ctypes.c_bool);
- getters and setters take `(instance, vrs, nValueReferences, values, nValues)`;
- there is no fmi2SetupExperiment (fmi3EnterInitializationMode takes the experiment), and
  fmi3DoStep reports eventHandlingNeeded / terminateSimulation / earlyReturn / lastSuccessfulTime
  through pointers instead of the fmi2Get*Status functions;
- the archive's binary lives in binaries/x86_64-linux, and the XML declares the independent
  variable `time`.

The model description is read with ElementTree, not fmpy, so that this module imports nothing
heavy: fmi3_cycles.py runs it under valgrind.
"""
import ctypes as C
import itertools
import os
import shutil
import struct
import tempfile
import threading
import xml.etree.ElementTree as ET
import zipfile

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
STATUS_NAMES = ["fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal"]

c_inst = C.c_void_p
c_state = C.c_void_p
c_status = C.c_int
c_size = C.c_size_t
c_vr = C.c_uint32
c_vr_p = C.POINTER(c_vr)
c_bool_p = C.POINTER(C.c_bool)
c_double_p = C.POINTER(C.c_double)
c_size_p = C.POINTER(c_size)
c_u64_p = C.POINTER(C.c_uint64)

LOG_MESSAGE = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
INTERMEDIATE_UPDATE = C.CFUNCTYPE(None, C.c_void_p, C.c_double, C.c_bool, C.c_bool, C.c_bool, C.c_bool,
                                  c_bool_p, c_double_p)
CLOCK_UPDATE = C.CFUNCTYPE(None, C.c_void_p)
PREEMPTION = C.CFUNCTYPE(None)
# NULL callbacks (ctypes wants an instance of the function type, not None).
NO_LOGGER = LOG_MESSAGE()
NO_INTERMEDIATE_UPDATE = INTERMEDIATE_UPDATE()
NO_CLOCK_UPDATE = CLOCK_UPDATE()
NO_PREEMPTION = PREEMPTION()

# The value types of fmi3Get*/fmi3Set* with `(instance, vrs, nvr, values, nValues)` and their C
# element types (String: pointers; Binary and Clock have other signatures, below).
VALUE_TYPES = {
    "Float32": C.c_float, "Float64": C.c_double,
    "Int8": C.c_int8, "UInt8": C.c_uint8, "Int16": C.c_int16, "UInt16": C.c_uint16,
    "Int32": C.c_int32, "UInt32": C.c_uint32, "Int64": C.c_int64, "UInt64": C.c_uint64,
    "Boolean": C.c_bool, "String": C.c_char_p,
}


def _signatures():
    I, st, sz = c_inst, c_status, c_size
    sig = {
        "fmi3GetVersion": (C.c_char_p, []),
        "fmi3SetDebugLogging": (st, [I, C.c_bool, sz, C.POINTER(C.c_char_p)]),
        "fmi3InstantiateModelExchange": (I, [C.c_char_p, C.c_char_p, C.c_char_p, C.c_bool, C.c_bool, C.c_void_p,
                                             LOG_MESSAGE]),
        "fmi3InstantiateCoSimulation": (I, [C.c_char_p, C.c_char_p, C.c_char_p, C.c_bool, C.c_bool, C.c_bool,
                                            C.c_bool, c_vr_p, sz, C.c_void_p, LOG_MESSAGE, INTERMEDIATE_UPDATE]),
        "fmi3InstantiateScheduledExecution": (I, [C.c_char_p, C.c_char_p, C.c_char_p, C.c_bool, C.c_bool,
                                                  C.c_void_p, LOG_MESSAGE, CLOCK_UPDATE, PREEMPTION, PREEMPTION]),
        "fmi3FreeInstance": (None, [I]),
        "fmi3EnterInitializationMode": (st, [I, C.c_bool, C.c_double, C.c_double, C.c_bool, C.c_double]),
        "fmi3ExitInitializationMode": (st, [I]),
        "fmi3EnterEventMode": (st, [I]),
        "fmi3Terminate": (st, [I]),
        "fmi3Reset": (st, [I]),
    }
    for name, ct in VALUE_TYPES.items():
        if name == "String":
            sig["fmi3GetString"] = (st, [I, c_vr_p, sz, C.POINTER(C.c_void_p), sz])
        else:
            sig[f"fmi3Get{name}"] = (st, [I, c_vr_p, sz, C.POINTER(ct), sz])
    sig["fmi3GetBinary"] = (st, [I, c_vr_p, sz, c_size_p, C.POINTER(C.c_void_p), sz])
    sig["fmi3GetClock"] = (st, [I, c_vr_p, sz, c_bool_p])
    for name, ct in VALUE_TYPES.items():
        sig[f"fmi3Set{name}"] = (st, [I, c_vr_p, sz, C.POINTER(ct), sz])
    sig["fmi3SetBinary"] = (st, [I, c_vr_p, sz, c_size_p, C.POINTER(C.c_void_p), sz])
    sig["fmi3SetClock"] = (st, [I, c_vr_p, sz, c_bool_p])
    sig.update({
        "fmi3GetNumberOfVariableDependencies": (st, [I, c_vr, c_size_p]),
        "fmi3GetVariableDependencies": (st, [I, c_vr, c_size_p, c_vr_p, c_size_p, C.POINTER(C.c_int), sz]),
        "fmi3GetFMUState": (st, [I, C.POINTER(c_state)]),
        "fmi3SetFMUState": (st, [I, c_state]),
        "fmi3FreeFMUState": (st, [I, C.POINTER(c_state)]),
        "fmi3SerializedFMUStateSize": (st, [I, c_state, c_size_p]),
        "fmi3SerializeFMUState": (st, [I, c_state, C.c_void_p, sz]),
        "fmi3DeserializeFMUState": (st, [I, C.c_void_p, sz, C.POINTER(c_state)]),
        "fmi3GetDirectionalDerivative": (st, [I, c_vr_p, sz, c_vr_p, sz, c_double_p, sz, c_double_p, sz]),
        "fmi3GetAdjointDerivative": (st, [I, c_vr_p, sz, c_vr_p, sz, c_double_p, sz, c_double_p, sz]),
        "fmi3EnterConfigurationMode": (st, [I]),
        "fmi3ExitConfigurationMode": (st, [I]),
        "fmi3GetIntervalDecimal": (st, [I, c_vr_p, sz, c_double_p, C.POINTER(C.c_int)]),
        "fmi3GetIntervalFraction": (st, [I, c_vr_p, sz, c_u64_p, c_u64_p, C.POINTER(C.c_int)]),
        "fmi3GetShiftDecimal": (st, [I, c_vr_p, sz, c_double_p]),
        "fmi3GetShiftFraction": (st, [I, c_vr_p, sz, c_u64_p, c_u64_p]),
        "fmi3SetIntervalDecimal": (st, [I, c_vr_p, sz, c_double_p]),
        "fmi3SetIntervalFraction": (st, [I, c_vr_p, sz, c_u64_p, c_u64_p]),
        "fmi3SetShiftDecimal": (st, [I, c_vr_p, sz, c_double_p]),
        "fmi3SetShiftFraction": (st, [I, c_vr_p, sz, c_u64_p, c_u64_p]),
        "fmi3EvaluateDiscreteStates": (st, [I]),
        "fmi3UpdateDiscreteStates": (st, [I, c_bool_p, c_bool_p, c_bool_p, c_bool_p, c_bool_p, c_double_p]),
        "fmi3EnterContinuousTimeMode": (st, [I]),
        "fmi3CompletedIntegratorStep": (st, [I, C.c_bool, c_bool_p, c_bool_p]),
        "fmi3SetTime": (st, [I, C.c_double]),
        "fmi3SetContinuousStates": (st, [I, c_double_p, sz]),
        "fmi3GetContinuousStateDerivatives": (st, [I, c_double_p, sz]),
        "fmi3GetEventIndicators": (st, [I, c_double_p, sz]),
        "fmi3GetContinuousStates": (st, [I, c_double_p, sz]),
        "fmi3GetNominalsOfContinuousStates": (st, [I, c_double_p, sz]),
        "fmi3GetNumberOfEventIndicators": (st, [I, c_size_p]),
        "fmi3GetNumberOfContinuousStates": (st, [I, c_size_p]),
        "fmi3EnterStepMode": (st, [I]),
        "fmi3GetOutputDerivatives": (st, [I, c_vr_p, sz, C.POINTER(C.c_int32), c_double_p, sz]),
        "fmi3DoStep": (st, [I, C.c_double, C.c_double, C.c_bool, c_bool_p, c_bool_p, c_bool_p, c_double_p]),
        "fmi3ActivateModelPartition": (st, [I, c_vr, C.c_double]),
    })
    return sig


SIGNATURES = _signatures()
assert len(SIGNATURES) == 75, len(SIGNATURES)

# -------------------------------------------------------------------------------------------------
# call counter and logger

_calls_lock = threading.Lock()
_calls = [0]


def count_calls():
    """Every fmi3 call made through any Binary of this process."""
    return _calls[0]


def _counting(f):
    def call(*args):
        with _calls_lock:
            _calls[0] += 1
        return f(*args)
    call.__name__ = f.__name__
    return call


# Messages per environment id: env id -> list of (status, category, message).
logs = {}
_env_ids = itertools.count(1)
_logs_lock = threading.Lock()


def new_env():
    """A fresh instanceEnvironment value (a small integer passed as the pointer), with its own
    log."""
    env = next(_env_ids)
    with _logs_lock:
        logs[env] = []
    return env


@LOG_MESSAGE
def log_message(env, status, category, message):
    entry = (status,
             category.decode(errors="replace") if category is not None else None,
             message.decode(errors="replace") if message is not None else None)
    with _logs_lock:
        logs.setdefault(env or 0, []).append(entry)


# -------------------------------------------------------------------------------------------------
# model description

class Variable:
    """One <Float64|Int32|Boolean|String|...> of ModelVariables."""

    def __init__(self, e):
        self.type = e.tag
        self.name = e.get("name")
        self.vr = int(e.get("valueReference"))
        self.causality = e.get("causality", "local")
        self.variability = e.get("variability", "discrete" if e.tag != "Float64" else "continuous")
        self.initial = e.get("initial")
        self.min = e.get("min")
        self.max = e.get("max")
        start = e.get("start")
        if e.tag == "String":
            s = e.find("Start")
            start = s.get("value") if s is not None else None
        self.start = start

    def start_value(self):
        """The start value as Python sees it (float, int, bool, str), or None."""
        if self.start is None:
            return None
        if self.type in ("Float64", "Float32"):
            return float(self.start)
        if self.type == "Boolean":
            return self.start in ("true", "1")
        if self.type == "String":
            return self.start
        return int(self.start)

    def __repr__(self):
        return f"<{self.type} {self.name} vr={self.vr} {self.causality}>"


class Description:
    """What the suites need of a modelDescription.xml 3.0 (or 2.0, for a twin's vrs)."""

    def __init__(self, xml_bytes):
        root = ET.fromstring(xml_bytes)
        self.root = root
        self.fmi_version = root.get("fmiVersion")
        self.token = root.get("instantiationToken") or root.get("guid")
        cs = root.find("CoSimulation")
        self.ident = cs.get("modelIdentifier")
        self.cs = dict(cs.attrib)
        de = root.find("DefaultExperiment")
        self.step = float(de.get("stepSize")) if de is not None and de.get("stepSize") else 1e-3
        self.stop = float(de.get("stopTime")) if de is not None and de.get("stopTime") else 1.0
        mv = root.find("ModelVariables")
        if self.fmi_version == "3.0":
            self.vars = [Variable(e) for e in mv]
        else:  # FMI 2.0: <ScalarVariable name vr ...><Real start/></ScalarVariable>
            self.vars = []
            for sv in mv.iter("ScalarVariable"):
                t = next(iter(sv))
                e = ET.Element({"Real": "Float64", "Integer": "Int32"}.get(t.tag, t.tag), {**sv.attrib, **t.attrib})
                self.vars.append(Variable(e))
        self.by_name = {v.name: v for v in self.vars}
        self.by_vr = {v.vr: v for v in self.vars}


def read_description(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        return Description(z.read("modelDescription.xml"))


# -------------------------------------------------------------------------------------------------
# one FMU binary

OWN = object()  # "the FMU's own instantiation token"


def _c_text(x):
    return x.encode() if isinstance(x, str) else x


class Binary:
    """One FMI 3.0 FMU, unpacked to a temporary folder, its shared library loaded with all 75
    functions declared; `b.DoStep(...)` calls fmi3DoStep, counted."""

    def __init__(self, fmu_path, tag=""):
        self.path = fmu_path
        with zipfile.ZipFile(fmu_path) as z:
            self.md = Description(z.read("modelDescription.xml"))
            self.dir = tempfile.mkdtemp(prefix=f"fmi3-{self.md.ident}{tag}-")
            z.extractall(self.dir)
        assert self.md.fmi_version == "3.0", f"{fmu_path} is FMI {self.md.fmi_version}"
        self.ident = self.md.ident
        self.token = self.md.token
        self.so = os.path.join(self.dir, "binaries", "x86_64-linux", self.ident + ".so")
        self.lib = C.CDLL(self.so)
        for name, (res, args) in SIGNATURES.items():
            f = getattr(self.lib, name)
            f.restype = res
            f.argtypes = args
            setattr(self, name[4:], _counting(f))
        self.vars = self.md.vars
        self.by_name = self.md.by_name
        self.table = [v for v in self.vars if v.causality != "independent"]
        self.by_type = {t: [v for v in self.table if v.type == t] for t in VALUE_TYPES}
        self.step = self.md.step
        self.stop = self.md.stop
        time = [v for v in self.vars if v.causality == "independent"]
        self.time_vr = time[0].vr if time else None
        self.resources = "file://" + os.path.join(self.dir, "resources")

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def instantiate(self, name="fmi3", token=OWN, env=None, logger=True, logging_on=False,
                    event_mode_used=False, early_return_allowed=False, required=None, n_required=None,
                    resource_path=None):
        """The raw fmi3InstantiateCoSimulation; returns the instance pointer (None for NULL).
        Strings may be str, bytes or None (NULL); `token` defaults to the FMU's own."""
        req = (c_vr * len(required))(*required) if required else None
        n = (len(required) if required else 0) if n_required is None else n_required
        return self.InstantiateCoSimulation(
            _c_text(name), _c_text(self.token if token is OWN else token), _c_text(resource_path),
            False, logging_on, event_mode_used, early_return_allowed, req, n,
            env, log_message if logger else NO_LOGGER, NO_INTERMEDIATE_UPDATE)

    def instance(self, name="fmi3", **kw):
        return Instance(self, name, **kw)


class StepResult:
    """What fmi3DoStep returned: its status and its four output arguments."""

    def __init__(self, status, event, terminate, early, last):
        self.status, self.event_handling_needed, self.terminate_simulation = status, event, terminate
        self.early_return, self.last_successful_time = early, last

    def __repr__(self):
        return (f"StepResult({STATUS_NAMES[self.status] if 0 <= self.status < 5 else self.status}, "
                f"event={self.event_handling_needed}, terminate={self.terminate_simulation}, "
                f"early={self.early_return}, last={self.last_successful_time!r})")


class Instance:
    """One fmi3Instance with its own environment id, so its log is its own."""

    def __init__(self, b, name="fmi3", logger=True, logging_on=False, token=OWN, **instantiate):
        """`instantiate`: further arguments of Binary.instantiate (early_return_allowed, ...)."""
        self.b = b
        self.name = name
        self.env = new_env()
        self.c = b.instantiate(name, token=token, env=self.env, logger=logger, logging_on=logging_on,
                               **instantiate)
        if not self.c:
            raise RuntimeError(f"fmi3InstantiateCoSimulation returned NULL: {self.log}")
        self.t = 0.0

    @property
    def log(self):
        return logs[self.env]

    def clear(self):
        logs[self.env].clear()

    def last_message(self):
        return self.log[-1][2] if self.log else None

    def errors(self):
        return [e for e in self.log if e[0] >= WARNING]

    def free(self):
        if self.c:
            self.b.FreeInstance(self.c)
            self.c = None

    # -- driving it into a state -------------------------------------------------------------
    def init(self, values=None, start=0.0, stop=None, tolerance=None):
        st = self.b.EnterInitializationMode(self.c, tolerance is not None, tolerance or 0.0, start,
                                            stop is not None, stop if stop is not None else 0.0)
        assert st == OK, self.log
        self.t = start
        if values:
            self.set_values(values)
        return self

    def step_mode(self, values=None, start=0.0, stop=None):
        self.init(values, start, stop)
        assert self.b.ExitInitializationMode(self.c) == OK, self.log
        return self

    def terminated(self):
        self.step_mode()
        assert self.b.Terminate(self.c) == OK, self.log
        return self

    def do_step(self, h=None, t=None, no_set_prior=True):
        """fmi3DoStep from the instance's time (or `t`) by `h`; the StepResult. The Python-side
        time advances by h when the step is OK."""
        h = self.b.step if h is None else h
        t = self.t if t is None else t
        ev, term, early = C.c_bool(True), C.c_bool(True), C.c_bool(True)
        last = C.c_double(float("nan"))
        st = self.b.DoStep(self.c, t, h, no_set_prior, C.byref(ev), C.byref(term), C.byref(early), C.byref(last))
        if st == OK:
            self.t = t + h
        return StepResult(st, ev.value, term.value, early.value, last.value)

    def step(self, h=None):
        """A step that must succeed."""
        r = self.do_step(h)
        assert r.status == OK, (r, self.log)
        return r

    # -- typed access ------------------------------------------------------------------------
    def set_values(self, values):
        for name, value in values.items():
            v = self.b.by_name[name]
            st = self.set(v.type, [v.vr], [value])
            assert st == OK, (name, value, self.log)

    def set(self, ty, vrs, values, n_values=None):
        n = len(vrs)
        vr = (c_vr * n)(*vrs) if n else None
        nv = len(values) if n_values is None else n_values
        if ty == "String":
            arr = (C.c_char_p * max(len(values), 1))(*[x if isinstance(x, bytes) else x.encode() for x in values])
        else:
            ct = VALUE_TYPES[ty]
            arr = (ct * max(len(values), 1))(*[(bool(x) if ty == "Boolean" else x) for x in values])
        return getattr(self.b, "Set" + ty)(self.c, vr, n, arr, nv)

    def get(self, ty, vrs, sentinel=None, n_values=None):
        """(status, values); values pre-filled with `sentinel` to see whether anything was
        written. Strings come back as bytes (None for a NULL pointer)."""
        n = len(vrs)
        vr = (c_vr * n)(*vrs) if n else None
        nv = n if n_values is None else n_values
        size = max(n, nv, 1)
        if ty == "String":
            out = (C.c_void_p * size)()
            st = self.b.GetString(self.c, vr, n, out, nv)
            return st, [C.string_at(p) if p else None for p in out[:n]]
        ct = VALUE_TYPES[ty]
        fill = sentinel if sentinel is not None else (False if ty == "Boolean" else 0)
        out = (ct * size)(*([fill] * size))
        st = getattr(self.b, "Get" + ty)(self.c, vr, n, out, nv)
        return st, list(out[:n])

    def time(self):
        """fmi3GetFloat64 of the independent variable."""
        st, (t,) = self.get("Float64", [self.b.time_vr])
        assert st == OK, self.log
        return t

    # -- FMU states --------------------------------------------------------------------------
    def get_state(self):
        s = c_state()
        st = self.b.GetFMUState(self.c, C.byref(s))
        assert st == OK and s.value, self.log
        return s

    def free_state(self, s):
        return self.b.FreeFMUState(self.c, C.byref(s))

    def serialize(self, s):
        size = c_size()
        assert self.b.SerializedFMUStateSize(self.c, s, C.byref(size)) == OK, self.log
        buf = C.create_string_buffer(size.value)
        assert self.b.SerializeFMUState(self.c, s, buf, size.value) == OK, self.log
        return buf.raw

    def deserialize(self, blob, into=None):
        """(status, state): into=None asks for a new state."""
        s = into if into is not None else c_state()
        buf = C.create_string_buffer(blob, len(blob)) if blob else C.create_string_buffer(1)
        st = self.b.DeserializeFMUState(self.c, buf, len(blob), C.byref(s))
        return st, s


# -------------------------------------------------------------------------------------------------
# reaching each state

STATES = ["Instantiated", "InitializationMode", "StepMode", "Terminated", "Error"]

# The calling-sequence states of an FMI 3.0 co-simulation instance, as the glue serializes them
# (postcard's variant index of fmi3_abi::Phase): used to forge the Error state.
PHASE_INDEX = {"Instantiated": 0, "ConfigurationMode": 1, "InitializationMode": 2, "StepMode": 3,
               "EventMode": 4, "ReconfigurationMode": 5, "Terminated": 6, "Error": 7}
# The serialized Core ends in phase | time f64 | start f64 | stop Option<f64> (None: 1 byte) |
# dirty bool: with no stop time, the phase is 19 bytes before the end of the payload.
PHASE_FROM_END = 19


def in_state(b, state, name=None, values=None):
    """A fresh instance of `b` in `state` (its log cleared)."""
    i = b.instance(name or f"in-{state}")
    if state == "InitializationMode":
        i.init(values)
    elif state == "StepMode":
        i.step_mode(values)
        i.step()
    elif state == "Terminated":
        i.terminated()
    elif state == "Error":
        force_error_state(i)
    elif state != "Instantiated":
        raise ValueError(state)
    i.clear()
    return i


def forge_phase(i, phase):
    """A blob of the instance's current state (in Step Mode, no stop time) with its phase byte
    rewritten to `phase` and the checksum made anew."""
    s = i.get_state()
    blob = i.serialize(s)
    assert i.free_state(s) == OK
    magic, version, token, payload = parse_blob(blob)
    k = len(payload) - PHASE_FROM_END
    assert payload[k] == PHASE_INDEX["StepMode"], "phase StepMode expected in the state tail"
    return build_blob(magic, version, token, payload[:k] + bytes([PHASE_INDEX[phase]]) + payload[k + 1:])


def force_error_state(i):
    """Drive an instance into the Error state. The Dahlquist model cannot fail, so for every FMU
    the same way is used: restore a correctly checksummed state whose phase field says Error."""
    i.step_mode()
    forged = forge_phase(i, "Error")
    st, e = i.deserialize(forged)
    assert st == OK, i.log
    assert i.b.SetFMUState(i.c, e) == OK, i.log
    assert i.free_state(e) == OK
    # proof it is in Error: a step is refused for the state
    assert i.do_step().status == ERROR
    assert "state Error" in i.last_message(), i.log


# -------------------------------------------------------------------------------------------------
# serialized states (the layout of fmu_model::snapshot, shared with FMI 2.0; see fmi_ctypes.py)

MAGIC3 = b"FMI3RSST"
MAGIC2 = b"FMI2RSST"


def fnv1a(data: bytes) -> int:
    h = 0xcbf29ce484222325
    for x in data:
        h = ((h ^ x) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def parse_blob(blob: bytes):
    """(magic, (format version, state version), token, payload) of MAGIC | format u32 | state
    u32 | token len u32 | token | payload len u64 | payload | FNV-1a u64."""
    magic, fmt, state, tlen = blob[:8], *struct.unpack_from("<III", blob, 8)
    token = blob[20:20 + tlen]
    (plen,) = struct.unpack_from("<Q", blob, 20 + tlen)
    start = 28 + tlen
    return magic, (fmt, state), token, blob[start:start + plen]


def build_blob(magic, version, token: bytes, payload: bytes, plen=None) -> bytes:
    """A blob with a correct checksum (what any writer can produce)."""
    body = magic + struct.pack("<III", version[0], version[1], len(token)) + token + \
        struct.pack("<Q", len(payload) if plen is None else plen) + payload
    return body + struct.pack("<Q", fnv1a(body))
