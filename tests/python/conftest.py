"""Shared fixtures of the interoperability suite: the packed FMUs under target/fmu."""
import contextlib
import os
import pathlib

import pytest

import fmi_ctypes

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = pathlib.Path(os.environ.get("FMU_DIR", ROOT / "target" / "fmu"))
# Every FMU the project ships; `cargo xtask pack` writes them. A missing one fails, never skips.
PROJECT_FMUS = ["dahlquist", "rotor", "pins", "controller"]


def fmu_path(name: str) -> str:
    path = FMU_DIR / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo xtask pack` first")
    return str(path)


@contextlib.contextmanager
def loaded(name: str):
    """The project FMU `name` loaded through ctypes (fmi_ctypes.Binary), closed when the block
    ends."""
    b = fmi_ctypes.Binary(fmu_path(name))
    try:
        yield b
    finally:
        b.close()


def available_fmus():
    return [n for n in PROJECT_FMUS if (FMU_DIR / f"{n}.fmu").exists()] or PROJECT_FMUS


@pytest.fixture(params=available_fmus())
def fmu(request):
    return fmu_path(request.param)


# Start values that make each FMU do something within a few steps (for state round trips).
LIVELY = {
    "dahlquist": {"k": 3.0, "u": 1.0},
    "rotor": {"vx0": 0.05, "vy0": 0.02, "omega0": 6.283185307179586, "drive.torque": 0.03378703},
    "pins": {"command": 1, "pin[1].force": 2000.0},
    "controller": {"omega": 140.0, "theta": 0.3, "x": 4.8e-3, "noise": 1e-4, "seed": 7},
}


# -- FMI 3.0 ----------------------------------------------------------------------------------
# `cargo xtask pack` writes the FMI 3.0 archive of each FMU to FMU_DIR/fmi3/<name>.fmu (the same
# binary as the FMI 2.0 one, which exports both fmi2* and fmi3*). Missing fails, as above.
FMU3_DIR = FMU_DIR / "fmi3"


def fmu3_path(name: str) -> str:
    path = FMU3_DIR / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo xtask pack` first")
    return str(path)


@contextlib.contextmanager
def loaded3(name: str):
    """The FMI 3.0 archive of project FMU `name` loaded through ctypes (fmi3_ctypes.Binary),
    closed when the block ends."""
    import fmi3_ctypes

    b = fmi3_ctypes.Binary(fmu3_path(name))
    try:
        yield b
    finally:
        b.close()


# -- the misuse suites' shared machinery (FMI 2.0 and 3.0) ---------------------------------
class Binaries:
    """Each FMU's binary loaded once per suite (`load(path)` of a binding), closed at its end."""

    def __init__(self, load, path_of):
        self.load, self.path_of, self.open = load, path_of, {}

    def __call__(self, name):
        if name not in self.open:
            self.open[name] = self.load(self.path_of(name))
        return self.open[name]

    def close(self):
        for b in self.open.values():
            b.close()


def report_calls(request, binaries, count_calls, version):
    """A module fixture's body: yields, then prints how many calls of `version` the suite made
    (past pytest's capture) and closes the binaries."""
    before = count_calls()
    yield
    n = count_calls() - before
    line = f"{version} misuse suite: {n} {version} calls tried on {len(binaries.open)} FMUs, process alive"
    capture = request.config.pluginmanager.getplugin("capturemanager")
    tr = request.config.pluginmanager.getplugin("terminalreporter")
    if capture is not None and tr is not None:
        with capture.global_and_fixture_disabled():
            tr.write_line("")
            tr.write_line(line)
    else:
        print(line)
    binaries.close()
