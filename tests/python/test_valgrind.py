"""Leaks and memory errors under valgrind memcheck, CI size (issue 9, item 2).

Compiles tests/valgrind/cycles.c with gcc and runs CYCLES full life cycles of each packed FMU
(instantiate / setup / init / 10 steps / FMU state get+serialize+deserialize+set+free / refused
calls / terminate / free) under `valgrind --leak-check=full --errors-for-leak-kinds=definite
--error-exitcode=1`. The long run (10,000 cycles per FMU) is `tests/valgrind/run.sh 10000`.
"""
import os
import pathlib
import re
import shutil
import subprocess
import zipfile

import pytest

from conftest import PROJECT_FMUS, fmu_path

ROOT = pathlib.Path(__file__).resolve().parents[2]
DRIVER = ROOT / "tests" / "valgrind" / "cycles.c"
DESCRIBE = ROOT / "tests" / "valgrind" / "describe.py"
CYCLES = int(os.environ.get("VALGRIND_CYCLES", "200"))
VALGRIND = ["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite", "--error-exitcode=1"]


def need(tool):
    if shutil.which(tool) is None:
        pytest.fail(f"{tool} is missing (apt-get install {tool})")


def compile_driver(out, *defines):
    need("gcc")
    subprocess.run(["gcc", "-O1", "-g", "-Wall", "-Wextra", "-Werror", *defines, "-o", str(out), str(DRIVER), "-ldl"],
                   check=True, capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    return compile_driver(tmp_path_factory.mktemp("vg") / "cycles")


def unpack(name, tmp):
    with zipfile.ZipFile(fmu_path(name)) as z:
        z.extractall(tmp)
    import sys
    guid, ident, step, *sets = subprocess.run(
        [sys.executable, str(DESCRIBE), str(tmp / "modelDescription.xml"), name],
        check=True, capture_output=True, text=True).stdout.split()
    return str(tmp / "binaries" / "linux64" / f"{ident}.so"), guid, step, sets


def run(driver, so, guid, step, sets, cycles, tmp, under_valgrind=True):
    log = tmp / "valgrind.log"
    cmd = ([*VALGRIND, f"--log-file={log}"] if under_valgrind else []) + \
        [str(driver), so, guid, str(cycles), step, *sets]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return r, (log.read_text() if under_valgrind else "")


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_cycles_without_valgrind_return_the_right_statuses(driver, name, tmp_path):
    so, guid, step, sets = unpack(name, tmp_path)
    r, _ = run(driver, so, guid, step, sets, 50, tmp_path, under_valgrind=False)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "failures=0" in r.stdout


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_no_leak_and_no_memory_error_under_valgrind(driver, name, tmp_path):
    need("valgrind")
    so, guid, step, sets = unpack(name, tmp_path)
    r, log = run(driver, so, guid, step, sets, CYCLES, tmp_path)
    print(r.stdout.strip())
    print("\n".join(line for line in log.splitlines() if re.search(r"lost:|reachable:|ERROR SUMMARY|heap usage", line)))
    assert r.returncode == 0, f"valgrind or the driver failed (rc {r.returncode}):\n{r.stderr[-2000:]}\n{log[-6000:]}"
    assert f"cycles={CYCLES} " in r.stdout and "failures=0" in r.stdout, r.stdout
    assert re.search(r"ERROR SUMMARY: 0 errors", log), log[-3000:]
    m = re.search(r"definitely lost: ([\d,]+) bytes", log)
    assert m is None or m.group(1) == "0", log[-3000:]
    assert "Invalid read" not in log and "Invalid write" not in log and "Invalid free" not in log


def test_the_valgrind_run_does_fail_on_a_definite_leak(tmp_path):
    """Control: the same command on a driver that leaks on purpose must fail."""
    need("valgrind")
    leaky = compile_driver(tmp_path / "leaky", "-DLEAK_CONTROL")
    so, guid, step, sets = unpack("dahlquist", tmp_path)
    r, log = run(leaky, so, guid, step, sets, 2, tmp_path)
    assert r.returncode != 0, "valgrind did not report a deliberate 4242-byte leak"
    assert re.search(r"definitely lost: 4,242 bytes in 1 blocks", log), log[-3000:]
