"""The FMI 3.0 archives in a third-party importer (fmpy 0.3.32), against their FMI 2.0 twins.

Both archives of an FMU carry the same binary, which exports fmi2* and fmi3*: the two interfaces
wrap one model, so every result must be the same bit for bit, whatever the interface. The FMI 2.0
archive is the independent reference here (its own suites check it against closed forms and
oracles); the FMI 3.0 one must match it, and pass the checks an FMI 3.0 importer makes:
fmpy's validator, the FMI 3.0 XSD, the archive layout, value references equal in both XMLs, one
independent variable `time`, and an FMU-state round trip through fmpy's FMI 3 API that continues
the trajectory bit for bit."""
import os
import shutil
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import fmi3_ctypes as F3
import fmi_ctypes as F2
from conftest import LIVELY, PROJECT_FMUS, fmu3_path, fmu_path

# Start values that change each FMU's run, picked from its XML (parameters and inputs).
CHANGED = {
    "dahlquist": {"k": 2.5, "x0": 3.0, "u": 0.5},
    "rotor": {**LIVELY["rotor"], "c1": 0.05, "pin.count": 3, "wall.mu": 0.3, "eps": 2e-3},
    "pins": {"count": 3, "command": 1, "pin[1].force": 2000.0, "feedback": True},
    "controller": LIVELY["controller"],
}
TYPE_OF_FMI2 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


@pytest.fixture(params=PROJECT_FMUS)
def name(request):
    return request.param


def descriptions(name):
    return read_model_description(fmu_path(name)), read_model_description(fmu3_path(name))


# -------------------------------------------------------------------------------------------------
# the archive and its XML

def test_fmpy_validation_finds_no_problem(name):
    assert validate_fmu(fmu3_path(name)) == []


def test_schema_valid_against_the_fmi3_xsd(name, tmp_path):
    from lxml import etree

    xsd = os.path.join(os.path.dirname(fmpy.__file__), "schema", "fmi3", "fmi3ModelDescription.xsd")
    schema = etree.XMLSchema(etree.parse(xsd))
    with zipfile.ZipFile(fmu3_path(name)) as z:
        doc = etree.fromstring(z.read("modelDescription.xml"))
    assert schema.validate(doc), schema.error_log


def test_archive_layout_and_the_75_fmi3_symbols(name, tmp_path):
    """FMI 3.0 puts the binary in binaries/x86_64-linux; it is the FMI 2.0 archive's binary
    (exporting both versions), and its fmi3* symbols are exactly the 75 of fmi3FunctionTypes.h."""
    md = read_model_description(fmu3_path(name))
    ident = md.coSimulation.modelIdentifier
    so3 = f"binaries/x86_64-linux/{ident}.so"
    with zipfile.ZipFile(fmu3_path(name)) as z:
        names = set(z.namelist())
        assert {"modelDescription.xml", "documentation/index.html", so3} <= names
        assert all("\\" not in n for n in names)
        assert not [n for n in names if n.startswith("binaries/linux64")], "an FMI 2.0 platform folder"
        binary3 = z.read(so3)
    with zipfile.ZipFile(fmu_path(name)) as z:
        assert z.read(f"binaries/linux64/{ident}.so") == binary3
    (tmp_path / "b.so").write_bytes(binary3)
    if shutil.which("nm") is None:
        pytest.fail("nm is missing (apt-get install binutils)")
    out = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "b.so")],
                         capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert {s for s in exported if s.startswith("fmi3")} == set(F3.SIGNATURES)
    assert len({s for s in exported if s.startswith("fmi2")}) == 34


def test_value_references_and_attributes_equal_in_both_versions(name):
    """Every variable of the table has the same value reference, causality, variability,
    initial, start, min and max in both XMLs; FMI 3.0 adds exactly one variable, the
    independent variable `time`, one past the table."""
    md2, md3 = descriptions(name)
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    independent = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [v.name for v in independent] == ["time"]
    assert set(v3) - set(v2) == {"time"} and set(v2) <= set(v3)
    assert independent[0].valueReference == len(md3.modelVariables) - 1 == len(md2.modelVariables)
    assert independent[0].type == "Float64" and independent[0].variability == "continuous"
    for n, a in v2.items():
        c = v3[n]
        assert c.valueReference == a.valueReference, n
        assert c.type == TYPE_OF_FMI2[a.type], n
        assert (c.causality, c.variability) == (a.causality, a.variability), n
        assert c.initial == a.initial, n
        assert c.start == a.start, (n, a.start, c.start)
        assert (c.min, c.max) == (a.min, a.max), n
        assert c.unit == a.unit, n
    # value references are unique in each version
    assert len({v.valueReference for v in md3.modelVariables}) == len(md3.modelVariables)


def test_model_structure_equal_in_both_versions(name):
    md2, md3 = descriptions(name)
    # fmpy resolves FMI 2.0's indices and FMI 3.0's value references to variables
    assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs]
    assert {u.variable.name for u in md3.initialUnknowns} == {u.variable.name for u in md2.initialUnknowns}
    assert md3.defaultExperiment.stopTime == md2.defaultExperiment.stopTime
    assert md3.defaultExperiment.stepSize == md2.defaultExperiment.stepSize
    # fmpy reads FMI 3.0's canGetAndSetFMUState into its FMI 2.0 spelling
    cs = md3.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    # what the instantiation refuses is what the XML does not offer
    assert not (cs.hasEventMode or cs.providesIntermediateUpdate or cs.mightReturnEarlyFromDoStep)
    assert not (cs.providesDirectionalDerivative or cs.providesAdjointDerivatives or cs.maxOutputDerivativeOrder)
    assert md3.modelExchange is None and md3.scheduledExecution is None
    assert md3.coSimulation.modelIdentifier == md2.coSimulation.modelIdentifier


def test_xml_start_values_are_what_the_binary_holds(name):
    """Through fmpy's FMI 3 API, in Initialization Mode: every variable with a start value in
    the XML reads back as that value."""
    md = read_model_description(fmu3_path(name))
    unzipdir = fmpy.extract(fmu3_path(name))
    try:
        s = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="agree")
        s.instantiate()
        s.enterInitializationMode(startTime=0.0)
        checked = 0
        for v in md.modelVariables:
            if v.start is None:
                continue
            get = {"Float64": s.getFloat64, "Int32": s.getInt32, "Boolean": s.getBoolean,
                   "String": s.getString}[v.type]
            (value,) = get([v.valueReference])
            expected = {"Float64": float, "Int32": int, "Boolean": lambda x: x in ("true", "1"),
                        "String": lambda x: x.encode() if isinstance(value, bytes) else x}[v.type](v.start)
            assert value == expected, f"{v.name}: binary {value!r} vs XML start {v.start!r}"
            checked += 1
        assert checked > 0
        s.exitInitializationMode()
        s.terminate()
        s.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


# -------------------------------------------------------------------------------------------------
# simulate_fmu: FMI 3.0 equals FMI 2.0

def assert_same_results(r2, r3, what):
    common = [c for c in r2.dtype.names if c in r3.dtype.names]
    assert set(r2.dtype.names) == set(r3.dtype.names), what
    assert len(common) > 1
    assert np.array_equal(r2["time"], r3["time"]), f"{what}: the output grids differ"
    differ = [c for c in common if not np.array_equal(r2[c], r3[c])]
    assert not differ, f"{what}: FMI 3.0 differs from FMI 2.0 in {differ}"


def test_simulate_with_defaults_equals_the_fmi2_twin(name):
    r2 = simulate_fmu(fmu_path(name))
    r3 = simulate_fmu(fmu3_path(name))
    assert len(r3) > 2
    assert_same_results(r2, r3, f"{name} defaults")


def test_simulate_with_changed_start_values_equals_the_fmi2_twin(name):
    values = CHANGED[name]
    r2 = simulate_fmu(fmu_path(name), start_values=values)
    r3 = simulate_fmu(fmu3_path(name), start_values=values)
    assert_same_results(r2, r3, f"{name} {values}")
    # not vacuous: the changed values changed the run
    default = simulate_fmu(fmu3_path(name))
    assert any(not np.array_equal(default[c], r3[c]) for c in r3.dtype.names if c != "time"), \
        f"{values} changed nothing in {name}'s outputs"


def test_start_time_and_tolerance_reach_the_model_as_in_fmi2():
    """FMI 3.0 passes the experiment to fmi3EnterInitializationMode instead of
    fmi2SetupExperiment: the same start time and tolerance give the same rotor run, and the
    tolerance does make a difference (the rotor's integrator takes it as its rtol)."""
    common = dict(start_values=LIVELY["rotor"], start_time=0.25, stop_time=0.5, output_interval=1e-3)
    r2 = simulate_fmu(fmu_path("rotor"), relative_tolerance=1e-4, **common)
    r3 = simulate_fmu(fmu3_path("rotor"), relative_tolerance=1e-4, **common)
    assert r3["time"][0] == 0.25
    assert_same_results(r2, r3, "rotor tolerance 1e-4 from t = 0.25")
    tight = simulate_fmu(fmu3_path("rotor"), relative_tolerance=1e-10, **common)
    assert not np.array_equal(tight["x"], r3["x"]), "the tolerance had no effect"


def one_load_of_both(name):
    """The FMI 3.0 archive's library loaded once, bound both as FMI 3.0 (fmi3_ctypes) and as
    FMI 2.0 (fmi_ctypes, with the FMI 2.0 XML): the two interfaces share one process image of
    the binary, its globals included."""
    b3 = F3.Binary(fmu3_path(name))
    b2 = F2.Binary(fmu_path(name), tag="-twin2")
    for fn, (res, args) in F2.SIGNATURES.items():
        f = getattr(b3.lib, fn)
        f.restype, f.argtypes = res, args
        setattr(b2, fn[4:], F2._counting(fn, f))
    return b2, b3


def test_each_interface_refuses_the_other_versions_token(name):
    """In one load of the binary: fmi2Instantiate takes the FMI 2.0 GUID only, and
    fmi3InstantiateCoSimulation the FMI 3.0 token only (the XMLs differ, so do their hashes)."""
    b2, b3 = one_load_of_both(name)
    try:
        assert b2.guid != b3.token
        env = F3.new_env()
        assert not b3.instantiate(token=b2.guid, env=env)
        assert "instantiationToken" in F3.logs[env][-1][2]
        with pytest.raises(RuntimeError):
            b2.instance("wrong-token", guid=b3.token)
        # and each with its own: both live side by side
        i2, i3 = b2.instance("own"), b3.instance("own")
        i2.free()
        i3.free()
    finally:
        b2.close()
        b3.close()


def test_both_interfaces_of_one_binary_agree_on_every_variable_at_every_step(name):
    """Through bare ctypes and one load of the binary, an FMI 2.0 and an FMI 3.0 instance fed
    the same start values and stepped interleaved read the same value of every variable
    (outputs, locals, calculated parameters) in Initialization Mode and after each of 40 steps."""
    b2, b3 = one_load_of_both(name)
    try:
        i2 = b2.instance("twin").init(CHANGED[name])
        i3 = b3.instance("twin").init(CHANGED[name])
        by_type2 = {t: [v.valueReference for v in b2.vars if v.type == t] for t in TYPE_OF_FMI2}

        def snapshot():
            rows = []
            for t2, t3 in TYPE_OF_FMI2.items():
                vrs = by_type2[t2]
                if not vrs:
                    continue
                st2, x2 = i2.get(t2, vrs)
                st3, x3 = i3.get(t3, vrs)
                assert st2 == st3 == 0, (i2.log, i3.log)
                if t2 == "Boolean":
                    x2 = [bool(x) for x in x2]
                rows.append((t2, x2, x3))
            return rows

        for t2, x2, x3 in snapshot():
            assert x2 == x3, f"{name}: {t2} values differ in Initialization Mode"
        assert b2.ExitInitializationMode(i2.c) == 0 and b3.ExitInitializationMode(i3.c) == 0
        moved = False
        first = snapshot()
        for k in range(40):
            assert i2.do_step() == 0, i2.log
            i3.step()
            rows = snapshot()
            for t2, x2, x3 in rows:
                assert x2 == x3, f"{name}: {t2} values differ after step {k + 1}"
            moved |= rows != first
        assert moved, f"{name}: nothing moved in 40 steps"
        i2.free()
        i3.free()
    finally:
        b2.close()
        b3.close()


# -------------------------------------------------------------------------------------------------
# FMU state through fmpy's FMI 3 API

@pytest.mark.parametrize("fmu_name", ["rotor", "dahlquist"])
def test_fmu_state_round_trip_through_fmpy_is_bit_exact(fmu_name):
    """getFMUState -> serializeFMUState -> freeFMUState ... deserializeFMUState -> setFMUState
    continues the trajectory bit for bit, and that continuation is the FMI 2.0 twin's."""
    md = read_model_description(fmu3_path(fmu_name))
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    step = float(md.defaultExperiment.stepSize)
    unzipdir = fmpy.extract(fmu3_path(fmu_name))
    try:
        s = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="state")
        s.instantiate()
        s.enterInitializationMode(startTime=0.0)
        set_fmi3(s, md, LIVELY[fmu_name])
        s.exitInitializationMode()
        t = 0.0
        for _ in range(10):
            s.doStep(t, step)
            t += step
        state = s.getFMUState()
        blob = s.serializeFMUState(state)
        s.freeFMUState(state)
        t_saved = t

        def run(t):
            rows = []
            for _ in range(25):
                event, terminate, early, last = s.doStep(t, step)
                assert (event, terminate, early) == (False, False, False)
                t += step
                assert last == t
                rows.append(s.getFloat64(outputs))
            return rows

        first = run(t_saved)
        restored = s.deserializeFMUState(blob)
        s.setFMUState(restored)
        s.freeFMUState(restored)
        assert s.getFloat64([len(md.modelVariables) - 1]) == [t_saved], "the restored time"
        second = run(t_saved)
        assert first == second  # exact equality of every float, not approx
        assert first[0] != first[-1], "the trajectory should move"
        # a second instance (no history at all) restored from the blob continues the same way
        o = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="other")
        o.instantiate()
        restored = o.deserializeFMUState(blob)
        o.setFMUState(restored)
        o.freeFMUState(restored)
        rows, t = [], t_saved
        for _ in range(25):
            o.doStep(t, step)
            t += step
            rows.append(o.getFloat64(outputs))
        assert rows == first
        o.terminate()
        o.freeInstance()
        s.terminate()
        s.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    assert first == fmi2_continuation(fmu_name, outputs, step, 10, 25)


def set_fmi3(s, md, values):
    by_name = {v.name: v for v in md.modelVariables}
    for n, value in values.items():
        v = by_name[n]
        {"Float64": s.setFloat64, "Int32": s.setInt32, "Boolean": s.setBoolean}[v.type]([v.valueReference], [value])


def fmi2_continuation(name, outputs, step, skip, n):
    """Outputs of steps skip+1 .. skip+n of the FMI 2.0 twin, through fmpy's FMI 2 API."""
    md = read_model_description(fmu_path(name))
    unzipdir = fmpy.extract(fmu_path(name))
    try:
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="twin")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        by_name = {v.name: v for v in md.modelVariables}
        for k, value in LIVELY[name].items():
            v = by_name[k]
            {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[v.type]([v.valueReference], [value])
        s.exitInitializationMode()
        t, rows = 0.0, []
        for k in range(skip + n):
            s.doStep(t, step)
            t += step
            if k >= skip:
                rows.append(s.getReal(outputs))
        s.terminate()
        s.freeInstance()
        return rows
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
