"""The Modelica Association's Reference FMUs, FMI 2.0 and FMI 3.0 sets (built by
scripts/reference-fmus.sh from third-party/Reference-FMUs), run under `cosim run-single` and under
`fmpy.simulate_fmu` on the same grid: every output both record is equal bit for bit, and both
end at the same time (Stair asks to terminate at t = 9 in both versions).

The FMUs were written by neither side, so they check the master's FMI 2.0 and FMI 3.0 import
against an independent importer. For the two FMI 3.0 FMUs that use more than FMI 2.0's types,
StateSpace (arrays sized by UInt64 structural parameters) and Feedthrough (every numeric type),
every variable fmpy records is compared, element by element, with inputs set away from zero.

The binary is the one in the target folder of the FMUs: CARGO_TARGET_DIR, else the parent of
FMU_DIR, else the checkout's target/.
"""
import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = pathlib.Path(
    os.environ.get("CARGO_TARGET_DIR")
    or pathlib.Path(os.environ.get("FMU_DIR", ROOT / "target" / "fmu")).parent
)
COSIM = TARGET / "release" / "cosim"
REFERENCE = TARGET / "reference-fmus"
MODELS = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "StateSpace", "VanDerPol"]
CASES = [(v, m) for v in ("2", "3") for m in MODELS if not (v == "2" and m == "StateSpace")]


def grid(md):
    de = md.defaultExperiment
    start = float(de.startTime) if de and de.startTime else 0.0
    stop = float(de.stopTime) if de and de.stopTime else start + 1.0
    step = float(de.stepSize) if de and de.stepSize else (stop - start) / 500
    return start, stop, step


def cosim_run(path, out, start, stop, step, extra=()):
    subprocess.run(
        [str(COSIM), "-q", "run-single", str(path), "--out", str(out),
         "--start", repr(start), "--stop", repr(stop), "--step", repr(step), *extra],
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
    if model == "StateSpace":
        # Its only output is the array y: one cosim column per element.
        assert [c for c in ours if c != "time"] == ["y[1]", "y[2]", "y[3]"], list(ours)
        assert np.array_equal(np.column_stack([ours[f"y[{k}]"] for k in (1, 2, 3)]), theirs["y"])
    else:
        assert common, f"no output recorded by both: cosim {list(ours)}, fmpy {theirs.dtype.names}"
    for c in common:
        a = np.asarray(theirs[c], dtype=float)
        assert np.array_equal(ours[c], a), f"{c}: largest difference {np.max(np.abs(ours[c] - a))}"


# Inputs and parameters set away from their start values, the same in both importers: every
# type's conversion is exercised (a negative Int8, UInt16's maximum, a Float32 that rounds).
SETS = {
    "Feedthrough": {
        "Float32_continuous_input": 0.1, "Float32_discrete_input": -2.5,
        "Float64_continuous_input": 1.25, "Float64_discrete_input": -3.0,
        "Float64_tunable_parameter": 7.5, "Int8_input": -128, "UInt8_input": 255,
        "Int16_input": -300, "UInt16_input": 65535, "Int32_input": -70000,
        "UInt32_input": 2147483647, "Int64_input": -2147483648, "UInt64_input": 12345,
        "Boolean_input": True, "Enumeration_input": 2,
    },
    "StateSpace": {"u": [4.0, -5.0, 6.5], "x0": [1.0, 0.0, -1.0],
                   "D": [2.0, 0, 0, 0, 1.0, 0, 0, 0, 0.5]},
}


def element_names(name, shape):
    """`y[1]`, ... and `A[1,1]`, `A[1,2]`, ... (row-major), the names cosim gives elements."""
    if not shape:
        return [name]
    index = np.ndindex(*shape)
    return [f"{name}[{','.join(str(i + 1) for i in ix)}]" for ix in index]


def cosim_set(name, value, shape):
    if not shape:
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        return [f"{name}={text}"]
    return [f"{n}={v!r}" for n, v in zip(element_names(name, shape), value)]


@pytest.mark.parametrize("model", ["Feedthrough", "StateSpace"])
def test_fmi3_every_variable_equals_fmpy(model, tmp_path):
    """Every variable fmpy records (all numeric types, Booleans, Enumerations, arrays element
    by element, parameters and locals too) has the same values under cosim on the same grid."""
    path = REFERENCE / "3" / "fmus" / f"{model}.fmu"
    if not COSIM.exists() or not path.exists():
        pytest.fail(f"{COSIM} or {path} is missing")
    md = read_model_description(str(path))
    start, stop, step = grid(md)
    recordable = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                  "Int64", "UInt64", "Boolean", "Enumeration"}
    variables = [v for v in md.modelVariables if v.type in recordable and v.name != "time"]
    shapes = {v.name: tuple(v.shape or ()) for v in variables}
    sets = SETS[model]
    extra = [x for v in variables for e in element_names(v.name, shapes[v.name]) for x in ("--record", e)]
    for name, value in sets.items():
        for kv in cosim_set(name, value, shapes[name]):
            extra += ["--set", kv]
    ours = cosim_run(path, tmp_path / "cosim", start, stop, step, extra)
    theirs = simulate_fmu(str(path), start_time=start, stop_time=stop, step_size=step,
                          output_interval=step, fmi_type="CoSimulation",
                          start_values=sets, output=[v.name for v in variables])
    assert np.array_equal(ours["time"], theirs["time"])
    compared = 0
    for v in variables:
        values = np.asarray(theirs[v.name]).reshape(len(theirs), -1).astype(float)
        for k, e in enumerate(element_names(v.name, shapes[v.name])):
            assert e in ours, f"cosim recorded no column {e}: {list(ours)}"
            a = values[:, k]
            assert np.array_equal(ours[e], a), f"{e}: cosim {ours[e][:3]}..., fmpy {a[:3]}..."
            compared += 1
    # Every element of every variable: StateSpace's 3 sizes, 4 matrices of 9 and 5 vectors of 3.
    assert compared == {"Feedthrough": 30, "StateSpace": 3 + 36 + 15}[model]
    assert compared == len(ours) - 1
    # The inputs were set: their values (and the outputs fed through) left zero.
    first = {e: ours[e][0] for e in ours}
    if model == "Feedthrough":
        assert first["UInt16_output"] == 65535 and first["Int8_output"] == -128
        assert first["Float32_continuous_output"] == float(np.float32(0.1))
    else:
        assert first["D[3,3]"] == 0.5 and first["u[2]"] == -5.0


def test_fmi3_binary_is_refused_by_name(tmp_path):
    path = REFERENCE / "3" / "fmus" / "Feedthrough.fmu"
    out = subprocess.run([str(COSIM), "-q", "run-single", str(path), "--out", str(tmp_path),
                          "--record", "Binary_output"], capture_output=True, text=True)
    assert out.returncode != 0
    assert "Feedthrough.Binary_output" in out.stderr and "Binary" in out.stderr, out.stderr
