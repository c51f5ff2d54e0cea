"""ecos (NTNU's co-simulation engine, ecospy on PyPI) runs the FMI 3.0 FMUs (issue 28 item 3).

- dahlquist alone follows its exact solution x(t) = u/k + (x0 - u/k) exp(-k t);
- the flagship closed loop of FMI 3.0 FMUs equals the same loop of FMI 2.0 FMUs under ecos bit
  for bit (one binary serves both archives), and agrees with `cosim` (Jacobi, which ecos uses)
  to 1e-10 m over its first 1.5 s. Not bit for bit: ecos accumulates t += h, cosim computes
  t = k h, and the plant integrates from the communication point it is given, so the two
  differ from the 10th step on by rounding, which the loop amplifies later.
ecos links Intel TBB (Debian's libtbb12), which scripts/test.sh installs.
"""
import math
import pathlib
import re
import subprocess

import ecospy
import numpy as np
import pandas as pd

from conftest import FMU_DIR, ROOT

COSIM = ROOT / "target" / "release" / "cosim"
FLAGSHIP = ROOT / "studies" / "flagship.toml"
STEPS = 3000


def test_dahlquist_follows_its_exact_solution():
    ss = ecospy.EcosSimulationStructure()
    ss.add_model("d", str(FMU_DIR / "fmi3" / "dahlquist.fmu"))
    k, u, x0 = 3.0, 1.0, 1.0
    ss.add_parameter_set("init", {"d::k": k, "d::u": u})
    with ecospy.EcosSimulation(structure=ss, step_size=0.01) as sim:
        sim.init(parameter_set="init")
        for _ in range(100):
            sim.step(1)
            t = sim.get_time()
            exact = u / k + (x0 - u / k) * math.exp(-k * t)
            assert abs(sim.get_real("d::x") - exact) < 1e-13, t
        assert sim.get_integer("d::steps") == 100
        sim.terminate()


def connections():
    text = FLAGSHIP.read_text().split("[connections]")[1].split("[record]")[0]
    return re.findall(r'^"([^"]+)" = "([^"]+)"$', text, re.M)


def ecos_loop(folder):
    """rotor.x at each communication point of the flagship loop built of `folder`'s FMUs."""
    ss = ecospy.EcosSimulationStructure()
    for n in ["rotor", "controller", "pins"]:
        ss.add_model(n, str(folder / f"{n}.fmu"))
    for a, b in connections():
        kind = "int" if ("command" in a or "slips" in a) else "bool" if a.endswith("inserted") else "real"
        getattr(ss, f"make_{kind}_connection")(a.replace(".", "::", 1), b.replace(".", "::", 1))
    ss.add_parameter_set("init", {"rotor::drive.torque": 0.03378703, "controller::f_res[1]": 2.229047})
    xs = []
    with ecospy.EcosSimulation(structure=ss, step_size=1e-3) as sim:
        sim.init(parameter_set="init")
        xs.append(sim.get_real("rotor::x"))
        for _ in range(STEPS):
            sim.step(1)
            xs.append(sim.get_real("rotor::x"))
        sim.terminate()
    return np.array(xs)


def cosim_jacobi(tmp_path):
    text = FLAGSHIP.read_text()
    assert 'algorithm = "gauss-seidel"' in text and "stop = 20.0" in text
    text = (text.replace('algorithm = "gauss-seidel"', 'algorithm = "jacobi"')
            .replace("stop = 20.0", f"stop = {STEPS * 1e-3}")
            .replace('"../target/fmu/', f'"{FMU_DIR}/fmi3/'))
    study = tmp_path / "flagship.toml"
    study.write_text(text)
    subprocess.run([str(COSIM), "-q", "run", str(study), "--out", str(tmp_path / "out")], check=True)
    return pd.read_csv(tmp_path / "out" / "cases" / "0000.csv")["rotor.x"].to_numpy()


def test_the_fmi3_flagship_under_ecos_equals_the_fmi2_one_and_agrees_with_cosim(tmp_path):
    x3 = ecos_loop(FMU_DIR / "fmi3")
    x2 = ecos_loop(FMU_DIR)
    assert np.array_equal(x3, x2), "ecos: the FMI 3.0 loop differs from the FMI 2.0 loop"
    xc = cosim_jacobi(tmp_path)
    assert len(xc) == len(x3) == STEPS + 1
    # The rotor moved: it left the centre by more than a micrometre.
    assert np.max(np.abs(xc[:1500])) > 1e-6
    assert np.max(np.abs(x3[:1500] - xc[:1500])) < 1e-10


def export_ssp(tmp_path, folder, name):
    """`cosim export-ssp` of the flagship built of `folder`'s FMUs (its base values)."""
    text = FLAGSHIP.read_text().replace('"../target/fmu/', f'"{folder}/')
    study = tmp_path / f"{name}.toml"
    study.write_text(text)
    ssp = tmp_path / f"{name}.ssp"
    subprocess.run([str(COSIM), "-q", "export-ssp", str(study), "-o", str(ssp)], check=True)
    return ssp


def test_the_exported_fmi3_ssp_runs_in_ecos_and_back_in_cosim(tmp_path):
    """SSP with FMI 3.0 components (issue 28 item 5): ecos runs the exported flagship with all
    its parameter sets (one name, the case's) and gives the loop built by hand; cosim reads it
    back and gives the FMI 2.0 SSP's trajectories bit for bit. (libcosim 0.0.6 does not load
    FMI 3.0 FMUs: it crashes on the Reference FMUs' FMI 3.0 Dahlquist as on ours.)"""
    ssp3 = export_ssp(tmp_path, FMU_DIR / "fmi3", "flagship3")
    ssp2 = export_ssp(tmp_path, FMU_DIR, "flagship2")
    xs = []
    with ecospy.EcosSimulation(ssp_path=str(ssp3), step_size=1e-3) as sim:
        sim.init(parameter_set="base")
        assert sim.get_real("rotor::drive.torque") == 0.03378703
        assert sim.get_real("controller::f_res[1]") == 2.229047
        xs.append(sim.get_real("rotor::x"))
        for _ in range(STEPS):
            sim.step(1)
            xs.append(sim.get_real("rotor::x"))
        sim.terminate()
    assert np.array_equal(np.array(xs), ecos_loop(FMU_DIR / "fmi3"))
    runs = []
    for ssp in (ssp2, ssp3):
        out = tmp_path / f"{ssp.stem}-run"
        subprocess.run([str(COSIM), "-q", "run-ssp", str(ssp), "--stop", "3", "--out", str(out)], check=True)
        runs.append((out / "results.csv").read_bytes())
    assert len(runs[0]) > 10000 and runs[0] == runs[1]
