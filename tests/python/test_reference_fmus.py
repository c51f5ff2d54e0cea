"""The Modelica Association's Reference FMUs, FMI 2.0 and FMI 3.0 sets (built by
scripts/reference-fmus.sh from third-party/Reference-FMUs), run under `cosim run-single` and under
`fmpy.simulate_fmu` on the same grid: every output both record is equal bit for bit, and both
end at the same time (Stair asks to terminate at t = 9 in both versions).

The FMUs were written by neither side, so they check the master's FMI 2.0 and FMI 3.0 import
against an independent importer. StateSpace (FMI 3.0 only) declares arrays and UInt64
parameters, which cosim does not move: it must run, and then only its time grid is compared.
"""
import csv
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
COSIM = ROOT / "target" / "release" / "cosim"
REFERENCE = ROOT / "target" / "reference-fmus"
MODELS = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "StateSpace", "VanDerPol"]
CASES = [(v, m) for v in ("2", "3") for m in MODELS if not (v == "2" and m == "StateSpace")]


def grid(md):
    de = md.defaultExperiment
    start = float(de.startTime) if de and de.startTime else 0.0
    stop = float(de.stopTime) if de and de.stopTime else start + 1.0
    step = float(de.stepSize) if de and de.stepSize else (stop - start) / 500
    return start, stop, step


def cosim_run(path, out, start, stop, step):
    subprocess.run(
        [str(COSIM), "-q", "run-single", str(path), "--out", str(out),
         "--start", repr(start), "--stop", repr(stop), "--step", repr(step)],
        check=True,
    )
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    number = {"true": 1.0, "false": 0.0}
    data = np.array([[number.get(x, None) if x in number else float(x) for x in r] for r in body])
    # Columns are `<instance>.<variable>`; the instance is the model's name.
    return {h.split(".", 1)[1] if "." in h else h: data[:, i] for i, h in enumerate(head)}


@pytest.mark.parametrize("version,model", CASES, ids=[f"fmi{v}-{m}" for v, m in CASES])
def test_cosim_equals_fmpy(version, model, tmp_path):
    if not COSIM.exists():
        pytest.fail(f"{COSIM} is missing: build it with `cargo build --release -p master`")
    path = REFERENCE / version / "fmus" / f"{model}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `bash scripts/reference-fmus.sh` first")
    md = read_model_description(str(path))
    assert md.fmiVersion.startswith(version)
    start, stop, step = grid(md)
    ours = cosim_run(path, tmp_path / "cosim", start, stop, step)
    theirs = simulate_fmu(str(path), start_time=start, stop_time=stop, step_size=step,
                          output_interval=step, fmi_type="CoSimulation")
    assert len(ours["time"]) == len(theirs), f"{len(ours['time'])} rows against fmpy's {len(theirs)}"
    assert np.array_equal(ours["time"], theirs["time"])
    common = [c for c in ours if c != "time" and c in theirs.dtype.names]
    if model != "StateSpace":
        assert common, f"no output recorded by both: cosim {list(ours)}, fmpy {theirs.dtype.names}"
    for c in common:
        a = np.asarray(theirs[c], dtype=float)
        assert np.array_equal(ours[c], a), f"{c}: largest difference {np.max(np.abs(ours[c] - a))}"
