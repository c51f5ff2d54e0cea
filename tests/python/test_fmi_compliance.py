"""Every project FMU against the checks third-party tools really make (FMI-CHECKLIST.md):
fmpy's validator, the FMI 2.0 XSD, the exported symbols, fmpy and libcosim runs, and an
FMU-state round trip that must continue the trajectory bit for bit."""
import contextlib
import os
import pathlib
import re
import shutil
import subprocess
import tempfile
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import LIVELY

CS_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}


def set_start_values(s, md, values):
    by_name = {v.name: v for v in md.modelVariables}
    for name, value in values.items():
        v = by_name[name]
        {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[v.type]([v.valueReference], [value])


def test_fmpy_validation_finds_no_problem(fmu):
    assert validate_fmu(fmu) == []


def test_schema_valid_against_fmpy_xsd(fmu, tmp_path):
    xsd = os.path.join(os.path.dirname(fmpy.__file__), "schema", "fmi2", "fmi2ModelDescription.xsd")
    with zipfile.ZipFile(fmu) as z:
        z.extract("modelDescription.xml", tmp_path)
    if shutil.which("xmllint") is None:
        pytest.fail("xmllint is missing: apt-get install libxml2-utils (.ci/run does)")
    r = subprocess.run(["xmllint", "--noout", "--schema", xsd, str(tmp_path / "modelDescription.xml")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# The binary serves the FMI 3.0 archive too (target/fmu/fmi3/): it also exports every function
# of fmi3Functions.h (read from the Reference FMUs' copy of the standard's header), no more.
FMI3_FUNCTIONS = set(re.findall(r"^FMI3_Export \w+\s+(fmi3\w+);", (
    pathlib.Path(__file__).resolve().parents[2] / "third-party" / "Reference-FMUs" / "include" / "fmi3Functions.h"
).read_text(), re.M))


def test_archive_layout_and_exactly_the_fmi2_and_fmi3_symbols(fmu, tmp_path):
    md = read_model_description(fmu)
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        assert "modelDescription.xml" in names
        assert "documentation/index.html" in names
        so = f"binaries/linux64/{ident}.so"
        assert so in names
        assert all("\\" not in n for n in names)
        z.extract(so, tmp_path)
    out = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / so)],
                         capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert len(CS_FUNCTIONS) == 34 and len(FMI3_FUNCTIONS) == 75
    assert exported == CS_FUNCTIONS | FMI3_FUNCTIONS


@contextlib.contextmanager
def initializing(fmu, md, name):
    """An fmpy instance `name` of `fmu` (model description `md`) set up at t = 0 and in
    initialization mode; terminated and freed after the block unless it failed, the extracted
    FMU removed in any case."""
    unzipdir = fmpy.extract(fmu)
    try:
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        yield s
        s.terminate()
        s.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


def test_xml_and_binary_agree(fmu):
    """Every variable of the XML is readable through its value reference with its declared type,
    and every start value equals what the binary holds after instantiation."""
    md = read_model_description(fmu)
    with initializing(fmu, md, "agree") as s:
        for v in md.modelVariables:
            get = {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean,
                   "String": s.getString}[v.type]
            (value,) = get([v.valueReference])
            if v.start is not None:
                expected = {"Real": float, "Integer": int, "Boolean": lambda b: b in ("true", "1", True),
                            "String": lambda x: x.encode() if isinstance(value, bytes) else x}[v.type](v.start)
                assert value == expected, f"{v.name}: binary {value!r} vs XML start {v.start!r}"
        s.exitInitializationMode()


def test_fmpy_simulates_with_defaults(fmu):
    md = read_model_description(fmu)
    res = simulate_fmu(fmu, fmi_type="CoSimulation")
    assert len(res) > 1
    assert res["time"][-1] == pytest.approx(float(md.defaultExperiment.stopTime))
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name].astype(float))), name


def test_libcosim_loads_steps_and_reads_outputs(fmu):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    md = read_model_description(fmu)
    step = float(md.defaultExperiment.stepSize)
    ex = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="lib"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    steps = 20
    assert ex.step(steps)
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    reals = [v.valueReference for v in outputs if v.type == "Real"]
    values = obs.last_real_values(idx, reals)
    assert len(values) == len(reals) and all(np.isfinite(values))
    # the same 20 steps in fmpy give the same outputs (both are fixed-step, no inputs)
    res = simulate_fmu(fmu, stop_time=steps * step, output_interval=step, output=[v.name for v in outputs if v.type == "Real"])
    for v, x in zip([v for v in outputs if v.type == "Real"], values):
        assert x == pytest.approx(res[v.name][-1], rel=1e-12, abs=1e-300), v.name


def test_fmu_state_round_trip_is_bit_exact(fmu):
    """get -> serialize -> deserialize -> set continues the trajectory bit for bit."""
    md = read_model_description(fmu)
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    step = float(md.defaultExperiment.stepSize)
    with initializing(fmu, md, "state") as s:
        set_start_values(s, md, LIVELY[md.coSimulation.modelIdentifier])
        s.exitInitializationMode()
        t = 0.0
        for _ in range(10):
            s.doStep(t, step)
            t += step
        state = s.getFMUstate()
        blob = s.serializeFMUstate(state)
        s.freeFMUstate(state)
        t_saved = t

        def run(t):
            rows = []
            for _ in range(25):
                s.doStep(t, step)
                t += step
                rows.append(s.getReal(outputs))
            return rows

        first = run(t_saved)
        restored = s.deSerializeFMUstate(blob)
        s.setFMUstate(restored)
        s.freeFMUstate(restored)
        second = run(t_saved)
        assert first == second  # exact equality of every float, not approx
        assert first[0] != first[-1], "the trajectory should move"
