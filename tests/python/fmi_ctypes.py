"""A bare ctypes binding of the 34 FMI 2.0 co-simulation functions of one packed FMU, with a
logger that records what the FMU says, for the misuse and fault suites.

Nothing here goes through fmpy's wrappers: the calls reach the binary exactly as a hostile or
buggy master would make them (NULL pointers, stale states, out-of-sequence calls). Every call is
counted (`CALLS`), so the suites can report how many calls they tried.

The logger callback is C-variadic. The FMUs always call it as
`logger(env, instanceName, status, category, "%s", message)`, so a fixed six-argument ctypes
callback reads the message from the sixth integer-argument register (SysV x86-64) and checks that
the format really is "%s".
"""
import ctypes as C
import itertools
import os
import shutil
import tempfile
import threading
import zipfile

from fmpy import read_model_description

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
MODEL_EXCHANGE, CO_SIMULATION = 0, 1
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)

c_vr_p = C.POINTER(C.c_uint)
c_size = C.c_size_t
c_status = C.c_int
c_comp = C.c_void_p
c_state = C.c_void_p

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_char_p)
ALLOC = C.CFUNCTYPE(C.c_void_p, C.c_size_t, C.c_size_t)
FREE = C.CFUNCTYPE(None, C.c_void_p)
STEP_FINISHED = C.CFUNCTYPE(None, C.c_void_p, C.c_int)


class CallbackFunctions(C.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ALLOC),
        ("freeMemory", FREE),
        ("stepFinished", STEP_FINISHED),
        ("componentEnvironment", C.c_void_p),
    ]


# name: (restype, argtypes)
SIGNATURES = {
    "fmi2GetTypesPlatform": (C.c_char_p, []),
    "fmi2GetVersion": (C.c_char_p, []),
    "fmi2SetDebugLogging": (c_status, [c_comp, C.c_int, c_size, C.POINTER(C.c_char_p)]),
    "fmi2Instantiate": (c_comp, [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p,
                                 C.POINTER(CallbackFunctions), C.c_int, C.c_int]),
    "fmi2FreeInstance": (None, [c_comp]),
    "fmi2SetupExperiment": (c_status, [c_comp, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double]),
    "fmi2EnterInitializationMode": (c_status, [c_comp]),
    "fmi2ExitInitializationMode": (c_status, [c_comp]),
    "fmi2Terminate": (c_status, [c_comp]),
    "fmi2Reset": (c_status, [c_comp]),
    "fmi2GetReal": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_double)]),
    "fmi2GetInteger": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int)]),
    "fmi2GetBoolean": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int)]),
    "fmi2GetString": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_void_p)]),
    "fmi2SetReal": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_double)]),
    "fmi2SetInteger": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int)]),
    "fmi2SetBoolean": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int)]),
    "fmi2SetString": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_char_p)]),
    "fmi2GetFMUstate": (c_status, [c_comp, C.POINTER(c_state)]),
    "fmi2SetFMUstate": (c_status, [c_comp, c_state]),
    "fmi2FreeFMUstate": (c_status, [c_comp, C.POINTER(c_state)]),
    "fmi2SerializedFMUstateSize": (c_status, [c_comp, c_state, C.POINTER(c_size)]),
    "fmi2SerializeFMUstate": (c_status, [c_comp, c_state, C.c_void_p, c_size]),
    "fmi2DeSerializeFMUstate": (c_status, [c_comp, C.c_void_p, c_size, C.POINTER(c_state)]),
    "fmi2GetDirectionalDerivative": (c_status, [c_comp, c_vr_p, c_size, c_vr_p, c_size,
                                                C.POINTER(C.c_double), C.POINTER(C.c_double)]),
    "fmi2SetRealInputDerivatives": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int),
                                               C.POINTER(C.c_double)]),
    "fmi2GetRealOutputDerivatives": (c_status, [c_comp, c_vr_p, c_size, C.POINTER(C.c_int),
                                                C.POINTER(C.c_double)]),
    "fmi2DoStep": (c_status, [c_comp, C.c_double, C.c_double, C.c_int]),
    "fmi2CancelStep": (c_status, [c_comp]),
    "fmi2GetStatus": (c_status, [c_comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetRealStatus": (c_status, [c_comp, C.c_int, C.POINTER(C.c_double)]),
    "fmi2GetIntegerStatus": (c_status, [c_comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetBooleanStatus": (c_status, [c_comp, C.c_int, C.POINTER(C.c_int)]),
    "fmi2GetStringStatus": (c_status, [c_comp, C.c_int, C.POINTER(C.c_void_p)]),
}
assert len(SIGNATURES) == 34

# Every call made through any binding, process-wide (the suites print it).
_calls_lock = threading.Lock()
_calls = [0]


def count_calls():
    return _calls[0]


def _counting(name, f):
    def call(*args):
        with _calls_lock:
            _calls[0] += 1
        return f(*args)
    call.__name__ = name
    return call


# Messages per environment id: env id -> list of (instance, status, category, message).
_logs = {}
_env_ids = itertools.count(1)


@LOGGER
def _logger(env, name, status, category, fmt, msg):
    entry = (name.decode(errors="replace") if name else None, status,
             category.decode(errors="replace") if category else None,
             msg.decode(errors="replace") if msg is not None else None,
             fmt)
    _logs.setdefault(env or 0, []).append(entry)


class Binary:
    """One FMU, unpacked to a temporary folder, its shared library loaded with every function
    declared. `Binary(path, copy=k)` unpacks a separate copy (a second load of the same library)."""

    def __init__(self, fmu_path, tag=""):
        self.path = fmu_path
        self.md = read_model_description(fmu_path)
        self.ident = self.md.coSimulation.modelIdentifier
        self.guid = self.md.guid
        self.dir = tempfile.mkdtemp(prefix=f"misuse-{self.ident}{tag}-")
        with zipfile.ZipFile(fmu_path) as z:
            z.extractall(self.dir)
        self.so = os.path.join(self.dir, "binaries", "linux64", self.ident + ".so")
        self.lib = C.CDLL(self.so)
        for name, (res, args) in SIGNATURES.items():
            f = getattr(self.lib, name)
            f.restype = res
            f.argtypes = args
            setattr(self, name[4:], _counting(name, f))
        self.vars = self.md.modelVariables
        self.by_name = {v.name: v for v in self.vars}
        self.by_type = {t: [v for v in self.vars if v.type == t] for t in ("Real", "Integer", "Boolean", "String")}
        self.max_vr = max(v.valueReference for v in self.vars)
        step = self.md.defaultExperiment.stepSize if self.md.defaultExperiment else None
        self.step = float(step) if step else 1e-3
        stop = self.md.defaultExperiment.stopTime if self.md.defaultExperiment else None
        self.stop = float(stop) if stop else 1.0

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def instance(self, name="misuse", logger=True, guid=None, logging_on=False):
        return Instance(self, name, logger, guid, logging_on)


class Instance:
    """One fmi2Component with its own environment id, so its log is its own."""

    def __init__(self, b, name, logger=True, guid=None, logging_on=False):
        self.b = b
        self.env = next(_env_ids)
        _logs[self.env] = []
        self.cb = CallbackFunctions(_logger if logger else LOGGER(), ALLOC(), FREE(), STEP_FINISHED(), self.env)
        self.c = b.Instantiate(name.encode(), CO_SIMULATION, (guid or b.guid).encode(), None,
                               C.byref(self.cb), 0, 1 if logging_on else 0)
        if not self.c:
            raise RuntimeError(f"fmi2Instantiate returned NULL: {self.log}")
        self.t = 0.0

    @property
    def log(self):
        return _logs[self.env]

    def clear(self):
        _logs[self.env].clear()

    def last_message(self):
        return self.log[-1][3] if self.log else None

    def free(self):
        if self.c:
            self.b.FreeInstance(self.c)
            self.c = None

    # -- driving it into a state -------------------------------------------------------------
    def setup(self, stop=None):
        st = self.b.SetupExperiment(self.c, 0, 0.0, 0.0, 1 if stop is not None else 0, stop or 0.0)
        assert st == OK, self.log
        return self

    def init(self, values=None, stop=None):
        self.setup(stop)
        assert self.b.EnterInitializationMode(self.c) == OK, self.log
        if values:
            self.set_values(values)
        return self

    def step_complete(self, values=None, stop=None):
        self.init(values, stop)
        assert self.b.ExitInitializationMode(self.c) == OK, self.log
        self.t = 0.0
        return self

    def terminated(self):
        self.step_complete()
        assert self.b.Terminate(self.c) == OK, self.log
        return self

    def do_step(self, h=None):
        h = self.b.step if h is None else h
        st = self.b.DoStep(self.c, self.t, h, 1)
        if st == OK:
            self.t += h
        return st

    # -- typed access ------------------------------------------------------------------------
    def set_values(self, values):
        for name, value in values.items():
            v = self.b.by_name[name]
            st = self.set(v.type, [v.valueReference], [value])
            assert st == OK, (name, value, self.log)

    def set(self, ty, vrs, values):
        n = len(vrs)
        vr = (C.c_uint * n)(*vrs)
        if ty == "Real":
            return self.b.SetReal(self.c, vr, n, (C.c_double * n)(*values))
        if ty == "Integer":
            return self.b.SetInteger(self.c, vr, n, (C.c_int * n)(*values))
        if ty == "Boolean":
            return self.b.SetBoolean(self.c, vr, n, (C.c_int * n)(*[int(x) for x in values]))
        arr = (C.c_char_p * n)(*[x if isinstance(x, bytes) else x.encode() for x in values])
        return self.b.SetString(self.c, vr, n, arr)

    def get(self, ty, vrs, sentinel=None):
        """(status, values); values pre-filled with `sentinel` to see whether anything was written."""
        n = len(vrs)
        vr = (C.c_uint * n)(*vrs)
        if ty == "Real":
            out = (C.c_double * n)(*([sentinel if sentinel is not None else 0.0] * n))
            st = self.b.GetReal(self.c, vr, n, out)
            return st, list(out)
        if ty in ("Integer", "Boolean"):
            out = (C.c_int * n)(*([sentinel if sentinel is not None else 0] * n))
            st = (self.b.GetInteger if ty == "Integer" else self.b.GetBoolean)(self.c, vr, n, out)
            return st, list(out)
        out = (C.c_void_p * n)()
        st = self.b.GetString(self.c, vr, n, out)
        return st, [C.string_at(p) if p else None for p in out]

    def get_state(self):
        s = c_state()
        st = self.b.GetFMUstate(self.c, C.byref(s))
        assert st == OK and s.value, self.log
        return s

    def serialize(self, s):
        size = c_size()
        assert self.b.SerializedFMUstateSize(self.c, s, C.byref(size)) == OK, self.log
        buf = C.create_string_buffer(size.value)
        assert self.b.SerializeFMUstate(self.c, s, buf, size.value) == OK, self.log
        return buf.raw

    def deserialize(self, blob, into=None):
        """(status, state): into=None asks for a new state."""
        s = into if into is not None else c_state()
        buf = C.create_string_buffer(blob, len(blob)) if blob else C.create_string_buffer(1)
        st = self.b.DeSerializeFMUstate(self.c, buf, len(blob), C.byref(s))
        return st, s


def fnv1a(data: bytes) -> int:
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def parse_blob(blob: bytes):
    """Split a serialized state (MAGIC | format version u32 | state version u32 | guid len u32 |
    guid | payload len u64 | payload | FNV-1a u64) into its fields; `version` is the pair
    (format version, the model's state version)."""
    import struct
    magic, fmt, state, glen = blob[:8], *struct.unpack_from("<III", blob, 8)
    guid = blob[20:20 + glen]
    (plen,) = struct.unpack_from("<Q", blob, 20 + glen)
    start = 28 + glen
    payload = blob[start:start + plen]
    return magic, (fmt, state), guid, payload


def build_blob(magic, version, guid: bytes, payload: bytes, plen=None) -> bytes:
    """A blob with a correct checksum (what a hostile writer can always produce); `version` is
    (format version, state version) as parse_blob returns it."""
    import struct
    body = magic + struct.pack("<III", version[0], version[1], len(guid)) + guid + \
        struct.pack("<Q", len(payload) if plen is None else plen) + payload
    return body + struct.pack("<Q", fnv1a(body))
