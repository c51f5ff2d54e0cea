"""Child process of test_fmi3_valgrind.py: N full FMI 3.0 life cycles of one FMU, for valgrind.

The FMI 2.0 driver is tests/valgrind/cycles.c; this one drives the fmi3* functions of the same
binary through fmi3_ctypes (no fmpy, nothing heavy imported), so that valgrind watches the FMU
behind a thin ctypes layer. Each cycle:

  instantiate -> refused step -> enter init (experiment) -> start values -> exit init -> 10 steps
  -> every getter on two value references that move with the cycle (some refused: wrong type or
  unknown) -> refused calls (unknown reference, NaN input, wrong communication point,
  unsupported functions) -> the time -> FMU state: get, get into it, size, serialize,
  deserialize new and into existing, truncated and corrupt blobs refused, set, free, double free
  refused, step from the restored time -> every 7th cycle reset and a stop time -> terminate
  twice -> free.

usage: fmi3_cycles.py <fmi3 archive> <cycles> [name=value ...]   (Float64 start values)
       fmi3_cycles.py --leak-control <fmi3 archive> 1     (also leaks one instance on purpose)

Prints `cycles=N calls=C messages=M failures=F` and exits non-zero if a legal call failed or a
refused call was accepted.
"""
import ctypes as C
import sys

import fmi3_ctypes as F

failures = 0


def expect(what, status, want):
    global failures
    if status != want:
        print(f"{what}: returned {status}, expected {want}", file=sys.stderr)
        failures += 1


def main(argv):
    global failures
    leak_control = argv[:1] == ["--leak-control"]
    if leak_control:
        argv = argv[1:]
    path, cycles, sets = argv[0], int(argv[1]), argv[2:]
    b = F.Binary(path, tag="-vg")
    values = {}
    for s in sets:
        n, v = s.split("=", 1)
        values[n] = float(v)
    set_vrs = [b.by_name[n].vr for n in values]
    step = b.step
    messages = 0
    string_bytes = 0
    try:
        for n in range(cycles):
            i = b.instance(f"cycle{n}", logging_on=(n % 50 == 0))
            expect("step before init", i.do_step(step).status, F.ERROR)
            expect("enter init", b.EnterInitializationMode(i.c, False, 0.0, 0.0, False, 0.0), F.OK)
            if values:
                expect("start values", i.set("Float64", set_vrs, list(values.values())), F.OK)
            expect("exit init", b.ExitInitializationMode(i.c), F.OK)
            for _ in range(10):
                expect("step", i.do_step(step).status, F.OK)
            # every getter on two moving references: right type, wrong type or unknown
            vrs = [n % 80, n % 80 + 1]
            for ty in ("Float64", "Int32", "Boolean", "Float32", "UInt64"):
                i.get(ty, vrs)
            for vr in vrs:
                st, (s,) = i.get("String", [vr])
                if st == F.OK:
                    string_bytes += len(s)
            expect("unknown vr", i.get("Float64", [100000 + n])[0], F.ERROR)
            if set_vrs:
                expect("NaN input", i.set("Float64", set_vrs[:1], [float("nan")]), F.ERROR)
            expect("wrong communication point", i.do_step(step, t=i.t + 1.0).status, F.ERROR)
            expect("event mode", b.EnterEventMode(i.c), F.ERROR)
            d = (C.c_double * 1)()
            vr = (F.c_vr * 1)(0)
            expect("derivative", b.GetDirectionalDerivative(i.c, vr, 1, vr, 1, d, 1, d, 1), F.ERROR)
            st, (t,) = i.get("Float64", [b.time_vr])
            expect("time", st if t == i.t else F.ERROR, F.OK)
            # FMU state
            s = i.get_state()
            expect("get into", b.GetFMUState(i.c, C.byref(s)), F.OK)
            blob = i.serialize(s)
            st, s2 = i.deserialize(blob)
            expect("deserialize", st, F.OK)
            expect("deserialize into", i.deserialize(blob, into=s2)[0], F.OK)
            expect("truncated", i.deserialize(blob[:-1])[0], F.ERROR)
            bad = bytearray(blob)
            bad[len(bad) // 2] ^= 0x5A
            expect("corrupt", i.deserialize(bytes(bad))[0], F.ERROR)
            expect("set state", b.SetFMUState(i.c, s2), F.OK)
            stale = F.c_state(s2.value)
            expect("free state", i.free_state(s2), F.OK)
            expect("double free", i.free_state(stale), F.ERROR)
            expect("set stale", b.SetFMUState(i.c, stale), F.ERROR)
            expect("step after restore", i.do_step(step).status, F.OK)
            if n % 2:  # every other cycle a state is left for fmi3FreeInstance to free
                expect("free state", i.free_state(s), F.OK)
            if n % 7 == 0:
                expect("reset", b.Reset(i.c), F.OK)
                expect("enter init", b.EnterInitializationMode(i.c, False, 0.0, 0.0, True, 1.0), F.OK)
                expect("exit init", b.ExitInitializationMode(i.c), F.OK)
                i.t = 0.0
                expect("past the stop time", i.do_step(2.0).status, F.ERROR)
                expect("step", i.do_step(step).status, F.OK)
            expect("terminate", b.Terminate(i.c), F.OK)
            expect("terminate again", b.Terminate(i.c), F.ERROR)
            for status, _, msg in i.log:
                messages += 1
                if status >= F.WARNING and not msg.startswith("fmi3"):
                    print(f"message does not name a function: {msg}", file=sys.stderr)
                    failures += 1
            i.free()
            F.logs.pop(i.env, None)
        b.FreeInstance(None)
        if leak_control:
            # a deliberate definite leak inside the FMU: an instance whose pointer is dropped
            c = b.instantiate("leaked", env=None)
            expect("leaked instance", 0 if c else 1, 0)
            del c
    finally:
        b.close()
    print(f"cycles={cycles} calls={F.count_calls()} messages={messages} string_bytes={string_bytes} "
          f"failures={failures}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
