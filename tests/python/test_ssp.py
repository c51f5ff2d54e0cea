"""SSP 1.0 against other tools (issue 16, item 1).

- `cosim export-ssp` writes archives that validate against the SSP 1.0 XSDs (tests/data/ssp,
  copied from fmpy/ssp/schema with their licence headers);
- libcosim (libcosimpy's `CosimExecution.from_ssp_file`) runs the exported flagship: it agrees
  with `cosim run-ssp --algorithm jacobi` to the bit on every discrete variable and to the
  rotor's integration tolerance on the continuous ones; they part only through libcosim's
  nanosecond time points, so the bit-for-bit check is made on each master's own grid, as
  BENCHMARKS.md does: a Jacobi loop over fmpy's FMU2Slave, built from the SSD as fmpy reads it,
  equals cosim on cosim's points (start + k h) and libcosim on libcosim's (k h_ns / 1e9);
- fmpy's own SSP runner (`fmpy.ssp.simulation.simulate_ssp`) runs it too, given the parameter
  values as a parameter set, because it does not apply the SSD's ParameterBindings (see
  test_fmpy_ignores_the_ssd_parameter_bindings for what else it lacks);
- a study that links calculated parameters into parameters (tests/data/parameter-links.toml)
  is exported with those links as the values the FMUs compute for each case (fmpy computes the
  same ones), and its cases run in an fmpy loop and in libcosim as in cosim;
- an SSP written by hand in fmpy's and OMSimulator's conventions (system-level parameter
  binding with component.variable names, an .ssv file, OMSimulator's FixedStepMaster annotation,
  no cosim annotation), around the project's dahlquist.fmu and a pythonfmu FMU, is read and
  run by cosim (and by fmpy).

    cd tests/python && FMU_DIR=/work/main/target/fmu ../../.venv/bin/python -m pytest -q test_ssp.py
"""
import csv
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
import site
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
import cosim_ssp  # noqa: E402  (the users' helper, python/cosim_ssp.py)

from conftest import ROOT, fmu_path

COSIM = ROOT / "target" / "release" / "cosim"
XSD = ROOT / "tests" / "data" / "ssp"
FLAGSHIP = ROOT / "studies" / "flagship.toml"
STOP = 2.0
H = 1e-3
# Compared variables: every connected or recorded Real/Integer of the flagship that libcosim's
# time-series observer can sample (it has no Booleans).
REALS = ["rotor.x", "rotor.y", "rotor.omega", "rotor.energy", "pins.pin[1].protrusion",
         "pins.pin[2].protrusion", "pins.pin[3].protrusion", "pins.pin[4].protrusion",
         "controller.omega_est", "controller.r_est"]
INTS = ["controller.command", "rotor.impacts.pins", "rotor.impacts.wall"]
DISCRETE = [v for v in REALS if v.startswith("pins.")] + INTS


def cosim(*args, env=None, check=True):
    if not COSIM.exists():
        pytest.fail(f"{COSIM} is missing: build it with `cargo build --release -p master`")
    r = subprocess.run([str(COSIM), *map(str, args)], capture_output=True, text=True, timeout=600,
                       env=env)
    if check and r.returncode != 0:
        pytest.fail(f"cosim {' '.join(map(str, args))} exited {r.returncode}:\n{r.stdout}{r.stderr}")
    return r


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [float(x[k]) for x in rows] for k in rows[0]}


def schema(name):
    from lxml import etree
    return etree.XMLSchema(etree.parse(str(XSD / name)))


def assert_valid(xsd, xml_bytes, what):
    from lxml import etree
    s = schema(xsd)
    doc = etree.fromstring(xml_bytes)
    assert s.validate(doc), f"{what}: " + "; ".join(str(e) for e in s.error_log)


@pytest.fixture(scope="module")
def flagship(tmp_path_factory):
    """The flagship's active-pins case as an SSP, and cosim's Jacobi run of it to STOP."""
    for n in ("rotor", "pins", "controller"):
        fmu_path(n)
    d = tmp_path_factory.mktemp("ssp")
    ssp = d / "flagship.ssp"
    cosim("export-ssp", FLAGSHIP, "-o", ssp, "--case", "active-pins")
    cosim("-q", "run-ssp", ssp, "--algorithm", "jacobi", "--stop", STOP, "--out", d / "jacobi")
    return {"dir": d, "ssp": ssp, "cosim": read_csv(d / "jacobi" / "results.csv")}


# --------------------------------------------------------------------------- schema

def test_exported_archives_validate_against_the_ssp_1_0_xsds(flagship, tmp_path):
    with zipfile.ZipFile(flagship["ssp"]) as z:
        names = set(z.namelist())
        assert {"SystemStructure.ssd", "resources/rotor.fmu", "resources/pins.fmu",
                "resources/controller.fmu"} <= names
        assert_valid("SystemStructureDescription.xsd", z.read("SystemStructure.ssd"), "flagship.ssd")
    # A case with its values in .ssv files, and E3 (a load pulse, parameter connections).
    ssp = tmp_path / "nopins.ssp"
    cosim("export-ssp", FLAGSHIP, "-o", ssp, "--case", "no-pins", "--ssv")
    with zipfile.ZipFile(ssp) as z:
        assert_valid("SystemStructureDescription.xsd", z.read("SystemStructure.ssd"), "no-pins.ssd")
        ssvs = [n for n in z.namelist() if n.endswith(".ssv")]
        assert sorted(ssvs) == ["resources/controller.ssv", "resources/rotor.ssv"]
        for n in ssvs:
            assert_valid("SystemStructureParameterValues.xsd", z.read(n), n)
        assert b'name="pin.count"><ssv:Integer value="0"/>' in z.read("resources/rotor.ssv")
    ssp = tmp_path / "e3.ssp"
    cosim("export-ssp", ROOT / "studies" / "e3-rig-impulse-at-50hz.toml", "-o", ssp)
    with zipfile.ZipFile(ssp) as z:
        assert_valid("SystemStructureDescription.xsd", z.read("SystemStructure.ssd"), "e3.ssd")


def test_fmpy_reads_the_exported_ssd(flagship):
    from fmpy.ssp.ssd import read_ssd, find_components
    ssd = read_ssd(str(flagship["ssp"]))  # validates against fmpy's own copy of the XSD
    comps = {c.name: c for c in find_components(ssd.system)}
    assert set(comps) == {"rotor", "pins", "controller"}
    assert len(ssd.system.connections) == 18
    values = {p.name: p.value for b in comps["rotor"].parameterBindings for s in b.parameterValues
              for p in s.parameters}
    assert values == {"drive.torque": "0.03378703"}


# --------------------------------------------------------------------------- libcosim

def run_libcosim(ssp, stop):
    """libcosim on the SSP (its step from the OSP annotation): {variable: [values at k = 0..n]}."""
    from fmpy import read_model_description
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    with zipfile.ZipFile(ssp) as z:
        mds = {}
        for inst in index:
            with z.open(f"resources/{inst}.fmu") as f:
                mds[inst] = {v.name: v for v in read_model_description(f).modelVariables}
    types = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
    for name in REALS + INTS:
        inst, var = name.split(".", 1)
        obs.start_time_series(index[inst], mds[inst][var].valueReference, types[mds[inst][var].type])
    n = int(round(stop / H))
    assert ex.step(n)
    out = {}
    for name in REALS + INTS:
        inst, var = name.split(".", 1)
        v = mds[inst][var]
        get = obs.time_series_real_samples if v.type == "Real" else obs.time_series_integer_samples
        tp, steps, vals = get(index[inst], v.valueReference, from_step=0, sample_count=n + 1)
        # The sample of step k is the state after k steps, at t = k h.
        out[name] = dict(zip(steps, vals))
        out["time"] = dict(zip(steps, [t * 1e-9 for t in tp]))
    return out


def fmpy_jacobi(ssp, stop, grid):
    """A Jacobi loop over fmpy's FMU2Slave, built from the SSD as fmpy reads it: the parameter
    bindings set before initialization, the connections passed until they settle in
    initialization mode, then every input set from the outputs, every FMU stepped, every output
    read. `grid` "cosim": t_k = k h; "ns": libcosim's t_k = (k h_ns) / 1e9. The step passed is
    t_{k+1} - t_k, as both masters pass it."""
    import fmpy
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.ssp.ssd import read_ssd, find_components

    ssd = read_ssd(str(ssp))
    comps = find_components(ssd.system)
    tmp = Path(fmpy.extract(str(ssp)))
    slaves, var = {}, {}
    for c in comps:
        md = read_model_description(str(tmp / c.source))
        var[c.name] = {v.name: v for v in md.modelVariables}
        s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(tmp / c.source)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
        s.instantiate()
        s.setupExperiment(startTime=0.0, stopTime=stop)
        for b in c.parameterBindings:
            for ps in b.parameterValues:
                for p in ps.parameters:
                    v = var[c.name][p.name]
                    if v.type == "Real":
                        s.setReal([v.valueReference], [float(p.value)])
                    elif v.type == "Integer":
                        s.setInteger([v.valueReference], [int(p.value)])
                    else:
                        s.setBoolean([v.valueReference], [p.value == "true"])
        slaves[c.name] = s
    get = lambda s, t: {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean}[t]
    put = lambda s, t: {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[t]
    links = []
    for c in ssd.system.connections:
        a = var[c.startElement][c.startConnector]
        b = var[c.endElement][c.endConnector]
        links.append((slaves[c.startElement], slaves[c.endElement], a.type, a.valueReference, b.valueReference))
    for s in slaves.values():
        s.enterInitializationMode()
    for _ in range(len(slaves) + 1):
        for sa, sb, ty, va, vb in links:
            put(sb, ty)([vb], get(sa, ty)([va]))
    for s in slaves.values():
        s.exitInitializationMode()

    def sample():
        row = {}
        for name in REALS + INTS:
            inst, v = name.split(".", 1)
            x = var[inst][v]
            row[name] = get(slaves[inst], x.type)([x.valueReference])[0]
        return row

    n = int(round(stop / H))
    h_ns = int(round(H * 1e9))
    rows = [sample()]
    t = 0.0
    for k in range(1, n + 1):
        t_next = k * H if grid == "cosim" else (k * h_ns) / 1e9
        vals = [get(sa, ty)([va]) for sa, sb, ty, va, vb in links]
        for (sa, sb, ty, va, vb), x in zip(links, vals):
            put(sb, ty)([vb], x)
        for s in slaves.values():
            s.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
        rows.append(sample())
        t = t_next
    for s in slaves.values():
        s.terminate()
        s.freeInstance()
    shutil.rmtree(tmp, ignore_errors=True)
    return {name: [r[name] for r in rows] for name in REALS + INTS}


def test_libcosim_runs_the_exported_flagship_as_cosim_does(flagship):
    n = int(round(STOP / H))
    lc = run_libcosim(flagship["ssp"], STOP)
    ours = flagship["cosim"]
    assert len(ours["time"]) == n + 1
    common = sorted(k for k in lc["rotor.x"] if k <= n)
    assert common == list(range(len(common))) and len(common) >= n, "libcosim sampled every step"
    report = []
    for name in REALS + INTS:
        a = [ours[name][k] for k in common]
        b = [lc[name][k] for k in common]
        if name in DISCRETE:
            assert a == b, f"{name}: cosim and libcosim differ on a discrete variable"
        d = max(abs(x - y) for x, y in zip(a, b))
        scale = max(abs(y) for y in b) or 1.0
        first = next((k for k, x, y in zip(common, a, b) if x != y), None)
        report.append(f"{name}: max |cosim - libcosim| {d:.3g} ({d / scale:.3g} of its scale), first differs at step {first}")
        # The rotor integrates to rtol 1e-8: points a last bit apart differ at that level.
        assert d <= 1e-7 * scale, report[-1]
    print("\n" + "\n".join(report))
    # The pins moved within the run (the comparison covers their insertion).
    assert max(ours["pins.pin[1].protrusion"]) > 0


def test_on_its_own_grid_each_master_equals_a_jacobi_loop_over_fmpy_to_the_bit(flagship):
    """cosim = fmpy loop on t_k = k h; libcosim = fmpy loop on libcosim's nanosecond points:
    the two masters run the same algorithm, and differ only through their time points."""
    n = int(round(STOP / H))
    ours = flagship["cosim"]
    mine = fmpy_jacobi(flagship["ssp"], STOP, "cosim")
    for name in REALS + INTS:
        assert ours[name] == [float(x) for x in mine[name]], f"{name}: cosim vs an fmpy Jacobi loop on k h"
    lc = run_libcosim(flagship["ssp"], STOP)
    ns = fmpy_jacobi(flagship["ssp"], STOP, "ns")
    steps = sorted(k for k in lc["rotor.x"] if k <= n)
    for name in REALS + INTS:
        assert [lc[name][k] for k in steps] == [ns[name][k] for k in steps], \
            f"{name}: libcosim vs an fmpy Jacobi loop on libcosim's points"


# --------------------------------------------------------------------------- fmpy's SSP runner

def flagship_parameter_set(ssp):
    """The SSD's parameter values as fmpy wants them: the helper users get (python/cosim_ssp.py)."""
    return cosim_ssp.ssd_parameter_set(ssp)


def test_the_libcosim_helper_reads_the_values_cosim_computes(flagship):
    """python/cosim_ssp.py's libcosim runner (quiet, values out) on the exported flagship: the
    same command and impact count as cosim's Jacobi run, the rotor within 1e-9 of its scale."""
    ours = flagship["cosim"]
    k = int(round(1.0 / H))
    got = cosim_ssp.libcosim_final_values(flagship["ssp"], 1.0, ["rotor.omega", "rotor.x", "controller.command"])
    assert got["controller.command"] == ours["controller.command"][k]
    assert abs(got["rotor.omega"] - ours["rotor.omega"][k]) <= 1e-9 * max(1.0, abs(ours["rotor.omega"][k]))
    assert abs(got["rotor.x"] - ours["rotor.x"][k]) <= 1e-9 * 5e-3


def test_fmpy_simulate_ssp_runs_the_exported_flagship(flagship):
    from fmpy.ssp.simulation import simulate_ssp
    stop = 1.0
    r = simulate_ssp(str(flagship["ssp"]), stop_time=stop, step_size=H,
                     parameter_set=flagship_parameter_set(flagship["ssp"]))
    ours = flagship["cosim"]
    n = len(r)
    assert n in (int(round(stop / H)), int(round(stop / H)) + 1)
    # fmpy labels each row with the time at the start of the step whose end it holds, and keeps
    # time as a running sum (t += h): its row k is cosim's point k + 1.
    for name in ["pins.pin[1].protrusion", "pins.pin[4].protrusion", "controller.command"]:
        assert [float(x) for x in r[name]] == ours[name][1:n + 1], name
    for name in ["rotor.x", "rotor.omega"]:
        d = max(abs(float(x) - y) for x, y in zip(r[name], ours[name][1:n + 1]))
        scale = max(abs(y) for y in ours[name][1:n + 1])
        assert d <= 1e-7 * scale, f"{name}: fmpy's SSP runner vs cosim: {d} of {scale}"


def test_fmpy_ignores_the_ssd_parameter_bindings(flagship):
    """What fmpy 0.3.32's simulate_ssp lacks, measured: it never applies the SSD's
    ParameterBindings (only a parameter_set argument), so the flagship's drive torque stays 0
    and the rotor does not spin up. (It also starts every connector at 0.0 instead of passing
    the initialized outputs, labels rows with the step's start, and sums time.)"""
    from fmpy.ssp.simulation import simulate_ssp
    r = simulate_ssp(str(flagship["ssp"]), stop_time=0.2, step_size=H)
    assert max(abs(float(x)) for x in r["rotor.omega"]) == 0.0
    assert flagship["cosim"]["rotor.omega"][200] > 1.0


# --------------------------------------------------------------------------- links into parameters

LINKS = ROOT / "tests" / "data" / "parameter-links.toml"
LINK_CASES = ["rig", "ideal-screw", "wide-gap"]
LINK_STOP = 5.0  # the study's stop: the FMUs get the same setupExperiment in every master


@pytest.fixture(scope="module")
def linked(tmp_path_factory):
    """tests/data/parameter-links.toml (calculated parameters linked into parameters: the rotor's
    gap into the pins and the controller, the pins' back-drive law into the rotor) run by cosim,
    and each of its cases exported: {case: (archive, cosim's CSV of the case)}."""
    for n in ("rotor", "pins", "controller"):
        fmu_path(n)
    d = tmp_path_factory.mktemp("links")
    cosim("-q", "run", LINKS, "--out", d / "study")
    out = {}
    for k, case in enumerate(LINK_CASES):
        ssp = d / f"{case}.ssp"
        cosim("-q", "export-ssp", LINKS, "-o", ssp, "--case", case)
        out[case] = (ssp, read_csv(d / "study" / "cases" / f"{k:04d}.csv"))
    return out


def fmpy_calculated(fmu, values, name):
    """The calculated parameter `name` of `fmu` after fmpy initializes it with the Real `values`."""
    import fmpy
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    tmp = fmpy.extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=tmp, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="alone")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    for n, x in values.items():
        s.setReal([vr[n]], [x])
    s.enterInitializationMode()
    s.exitInitializationMode()
    x = s.getReal([vr[name]])[0]
    s.terminate()
    s.freeInstance()
    shutil.rmtree(tmp, ignore_errors=True)
    return x


def test_linked_calculated_parameters_are_exported_as_the_values_the_fmus_compute(linked):
    """No connection is left for a link into a parameter; the destination's value in the case's
    parameter set is what the source FMU, initialized alone by fmpy with the case's values,
    computes."""
    from fmpy.ssp.ssd import find_components, read_ssd
    case_values = {"rig": ({}, {}), "ideal-screw": ({}, {"screw.friction": 0.0}),
                   "wide-gap": ({"R_b": 0.0565}, {})}
    for case, (ssp, _) in linked.items():
        ssd = read_ssd(str(ssp))
        for c in ssd.system.connections:
            assert c.startConnector != "r0" and not c.startConnector.startswith("backdrive."), case
        bound = {(comp.name, p.name): float(p.value) for comp in find_components(ssd.system)
                 for b in comp.parameterBindings for s in b.parameterValues for p in s.parameters}
        rotor, pins = case_values[case]
        r0 = fmpy_calculated(fmu_path("rotor"), rotor, "r0")
        assert bound[("pins", "gap")] == r0 and bound[("controller", "gap")] == r0, case
        for to, frm in [("pin.slip_impulse", "slip_impulse"), ("pin.slip_force", "holding_force"),
                        ("pin.stall_force", "push_force"), ("pin.slip_energy", "slip_energy")]:
            assert bound[("rotor", to)] == fmpy_calculated(fmu_path("pins"), pins, f"backdrive.{frm}"), (case, to)


def test_linked_cases_run_in_fmpy_and_libcosim_as_in_cosim(linked):
    """Each exported case runs: a Jacobi loop over fmpy that applies the SSD's bindings equals
    cosim's run of the study to the bit, and libcosim (which could not load the archive while
    the links were connections) equals the same loop on its nanosecond time points."""
    n = int(round(LINK_STOP / H))
    for case, (ssp, ours) in linked.items():
        mine = fmpy_jacobi(ssp, LINK_STOP, "cosim")
        for name in REALS + INTS:
            assert ours[name] == [float(x) for x in mine[name]], f"{case}: {name}: cosim vs fmpy"
        lc = run_libcosim(ssp, LINK_STOP)
        ns = fmpy_jacobi(ssp, LINK_STOP, "ns")
        steps = sorted(k for k in lc["rotor.x"] if k <= n)
        assert len(steps) >= n, f"{case}: libcosim sampled every step"
        for name in REALS + INTS:
            assert [lc[name][k] for k in steps] == [ns[name][k] for k in steps], f"{case}: {name}: libcosim"
    # The pins went in: the runs cover impacts on them, where the back-drive values act.
    assert max(linked["rig"][1]["rotor.impacts.pins"]) > 0


# --------------------------------------------------------------------------- another tool's SSP

HAND_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
    xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
    xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
    name="chain" version="1.0">
  <ssd:System name="root" description="dahlquist -> gain, written as OMSimulator and fmpy write SSPs">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="parameters">
            <ssv:Parameters>
              <ssv:Parameter name="decay.k"><ssv:Real value="2.0" unit="1/s"/></ssv:Parameter>
              <ssv:Parameter name="decay.x0"><ssv:Real value="3.0"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="decay" type="application/x-fmu-sharedlibrary" source="resources/dahlquist.fmu">
        <ssd:Connectors>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="gain" source="resources/Gain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/gain.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="decay" startConnector="x" endElement="gain" endConnector="u"/>
    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="0.01"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/>
</ssd:SystemStructureDescription>
"""

GAIN_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="gain">
  <ssv:Parameters>
    <ssv:Parameter name="k"><ssv:Real value="-4.0"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def python_env():
    """What a host needs to load a pythonfmu FMU: libpython preloaded, the venv's packages."""
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    if not lib.exists():
        pytest.skip(f"no {lib} to preload for pythonfmu")
    return dict(os.environ, LD_PRELOAD=str(lib), PYTHONPATH=site.getsitepackages()[0])


@pytest.fixture(scope="module")
def hand_ssp(tmp_path_factory):
    d = tmp_path_factory.mktemp("hand")
    pythonfmu = Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(pythonfmu), "build", "-f", str(ROOT / "master" / "tests" / "fmus" / "Gain.py"),
                    "-d", str(d)], check=True, capture_output=True)
    ssp = d / "chain.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", HAND_SSD)
        z.writestr("resources/gain.ssv", GAIN_SSV)
        z.write(fmu_path("dahlquist"), "resources/dahlquist.fmu")
        z.write(d / "Gain.fmu", "resources/Gain.fmu")
    return ssp


def test_an_ssp_in_other_tools_conventions_is_read_and_run(hand_ssp, tmp_path):
    assert_valid("SystemStructureDescription.xsd", HAND_SSD.encode(), "the hand-written SSD")
    assert_valid("SystemStructureParameterValues.xsd", GAIN_SSV.encode(), "gain.ssv")
    r = cosim("run", hand_ssp, "--out", tmp_path / "out", env=python_env())
    assert "completed at t = 1 after 100 steps" in r.stdout, r.stdout + r.stderr
    got = read_csv(tmp_path / "out" / "results.csv")
    # Jacobi (the default for an SSP without cosim's annotation): gain.u at step k is decay.x
    # at its start, and y = k u with gain.k = -4 from the .ssv; x = 3 e^{-2 t} from the system's
    # binding (decay.k, decay.x0).
    import math
    for k in range(101):
        t = k * 0.01
        assert abs(got["decay.x"][k] - 3.0 * math.exp(-2.0 * t)) < 1e-12, t
    for k in range(1, 101):
        assert got["gain.y"][k] == -4.0 * got["decay.x"][k - 1], k
    # The unpacked SSD, run from its folder with the step on the command line, agrees.
    d = tmp_path / "unpacked"
    zipfile.ZipFile(hand_ssp).extractall(d)
    cosim("-q", "run-ssp", d / "SystemStructure.ssd", "--step", "0.01", "--out", tmp_path / "ssd", env=python_env())
    assert read_csv(tmp_path / "ssd" / "results.csv") == got


def test_fmpy_runs_the_hand_written_ssp_too(hand_ssp):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd, read_ssv, ParameterSet, Parameter
    read_ssd(str(hand_ssp))
    ps = ParameterSet(name="p", parameters=[Parameter(name="decay.k", type="Real", value="2.0"),
                                            Parameter(name="decay.x0", type="Real", value="3.0")])
    ps.parameters += [Parameter(name="gain." + p.name, type=p.type, value=p.value)
                      for p in read_ssv(str(hand_ssp), resource="resources/gain.ssv").parameters]
    r = simulate_ssp(str(hand_ssp), stop_time=1.0, step_size=0.01, parameter_set=ps)
    import math
    # fmpy's row k holds the values after step k + 1; the connector decay.x then is x(t_{k+1}).
    assert abs(float(r["decay.x"][-1]) - 3.0 * math.exp(-2.0)) < 1e-9
