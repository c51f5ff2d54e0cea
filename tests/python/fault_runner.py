"""Child process of test_step_faults.py: one fmi2DoStep that may never return, run where a
hang can be killed. Reads a JSON spec from argv[1], prints one JSON line with what happened.

spec: {"fmu": path, "values": {name: value}, "h": step, "stop": optional stop time}
"""
import json
import math
import sys
import time

import fmi_ctypes as F


def main():
    spec = json.loads(sys.argv[1])
    b = F.Binary(spec["fmu"])
    try:
        i = b.instance("fault")
        i.step_complete(spec.get("values"), stop=spec.get("stop"))
        t0 = time.monotonic()
        st = b.DoStep(i.c, 0.0, float(spec["h"]), 1)
        elapsed = time.monotonic() - t0
        out = {"status": st, "seconds": elapsed, "log": [e[3] for e in i.log], "levels": [e[1] for e in i.log]}
        i.clear()
        if st != F.OK:
            # after a failed step: no further step, outputs still readable, reset brings it back
            out["again"] = b.DoStep(i.c, 0.0, b.step, 1)
            out["again_log"] = [e[3] for e in i.log]
            reals = [v.valueReference for v in b.by_type["Real"] if v.causality == "output"]
            gst, vals = i.get("Real", reals)
            out["get_status"] = gst
            out["outputs_finite"] = all(math.isfinite(x) for x in vals)
            out["reset"] = b.Reset(i.c)
            i.step_complete()
            out["after_reset_step"] = b.DoStep(i.c, 0.0, b.step, 1)
        i.free()
        print(json.dumps(out))
    finally:
        b.close()


if __name__ == "__main__":
    main()
