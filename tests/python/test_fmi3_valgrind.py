"""Leaks and memory errors of the fmi3* functions under valgrind memcheck, CI size: the FMI 3.0
half of test_valgrind.py.

The FMI 2.0 test compiles a C driver; this one drives the same binaries' fmi3* functions from
Python (fmi3_cycles.py over fmi3_ctypes, nothing else imported), run as `PYTHONMALLOC=malloc
valgrind --leak-check=full python fmi3_cycles.py <archive> <cycles>`. The interpreter has
findings of its own (uninitialised reads in its object allocator, possibly-lost blocks at
exit), so valgrind's exit code and ERROR SUMMARY cannot be the verdict: the log is split into
its records, and every error record and every definite or indirect leak whose stack runs
through the FMU's shared library fails the test. A control run leaks one fmi3 instance on
purpose and must be caught by the same filter.

Skipped when valgrind is not installed (apt-get install valgrind). VALGRIND_CYCLES sets the
number of cycles per FMU (200).
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

import fmi3_ctypes
from conftest import LIVELY, PROJECT_FMUS, fmu3_path

HERE = pathlib.Path(__file__).resolve().parent
DRIVER = HERE / "fmi3_cycles.py"
CYCLES = int(os.environ.get("VALGRIND_CYCLES", "200"))
VALGRIND = ["valgrind", "--leak-check=full", "--num-callers=40"]
ERROR_KINDS = ("Invalid read", "Invalid write", "Invalid free", "Mismatched free", "Conditional jump",
               "Use of uninitialised", "Syscall param", "Source and destination overlap", "Argument '")

needs_valgrind = pytest.mark.skipif(shutil.which("valgrind") is None,
                                    reason="valgrind is not installed (apt-get install valgrind)")


def start_values(name):
    """The Float64 ones of LIVELY, as name=value (the driver sets them in initialization)."""
    by_name = fmi3_ctypes.read_description(fmu3_path(name)).by_name
    return [f"{n}={v!r}" for n, v in LIVELY[name].items() if by_name[n].type == "Float64"]


def run(name, cycles, tmp, under_valgrind=True, control=False):
    log = tmp / "valgrind.log"
    cmd = ([*VALGRIND, f"--log-file={log}"] if under_valgrind else []) + \
        [sys.executable, str(DRIVER)] + (["--leak-control"] if control else []) + \
        [fmu3_path(name), str(cycles), *start_values(name)]
    env = {**os.environ, "PYTHONMALLOC": "malloc", "PYTHONDONTWRITEBYTECODE": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, cwd=HERE, env=env)
    return r, (log.read_text() if under_valgrind else "")


# How deep in a record's stack an FMU frame makes the finding the FMU's: deep enough for the
# allocator or libc function the FMU called (malloc, memcpy) and Rust's allocation wrappers,
# shallow enough that the interpreter's own findings inside the logger callback (which the FMU
# calls, so an FMU frame lies some ten frames below them) stay out.
TOP_FRAMES = 6


def fmu_records(log, ident):
    """valgrind's records (errors and leaks) with the FMU's library among the top frames."""
    lib = f"/binaries/x86_64-linux/{ident}.so"
    found = []
    for rec in re.split(r"\n==\d+== \n", log):
        frames = [line for line in rec.splitlines() if re.match(r"==\d+==\s+(at|by) 0x", line)]
        if any(lib in f for f in frames[:TOP_FRAMES]):
            found.append(rec)
    return found


def kind(record):
    if "definitely lost in loss record" in record:
        return "definitely lost"
    if "indirectly lost in loss record" in record:
        return "indirectly lost"
    if "possibly lost in loss record" in record:
        return "possibly lost"
    if "still reachable in loss record" in record:
        return "still reachable"
    return next((k for k in ERROR_KINDS if k in record), "other")


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_cycles_without_valgrind_return_the_right_statuses(name, tmp_path):
    r, _ = run(name, 50, tmp_path, under_valgrind=False)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "cycles=50 " in r.stdout and "failures=0" in r.stdout, r.stdout


@needs_valgrind
@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_no_leak_and_no_memory_error_in_the_fmu_under_valgrind(name, tmp_path):
    r, log = run(name, CYCLES, tmp_path)
    print(r.stdout.strip())
    print("\n".join(line for line in log.splitlines() if re.search(r"lost:|ERROR SUMMARY|heap usage", line)))
    assert r.returncode == 0, f"the driver failed under valgrind (rc {r.returncode}):\n{r.stderr[-3000:]}"
    assert f"cycles={CYCLES} " in r.stdout and "failures=0" in r.stdout, r.stdout
    assert "HEAP SUMMARY" in log and "LEAK SUMMARY" in log, log[-3000:]  # valgrind did its leak check
    ident = name  # the project's model identifiers are the FMU names
    bad = [rec for rec in fmu_records(log, ident) if kind(rec) not in ("possibly lost", "still reachable")]
    assert not bad, "valgrind findings inside the FMU:\n\n" + "\n\n".join(bad)[:8000]


@needs_valgrind
def test_the_valgrind_run_does_catch_a_leak_inside_the_fmu(tmp_path):
    """Control: the same run, with one instance leaked on purpose (its pointer dropped without
    fmi3FreeInstance), must report a definite leak allocated by fmi3InstantiateCoSimulation."""
    r, log = run("dahlquist", 2, tmp_path, control=True)
    assert r.returncode == 0, r.stderr[-3000:]
    found = [rec for rec in fmu_records(log, "dahlquist") if kind(rec) == "definitely lost"]
    assert found, f"valgrind did not report the deliberately leaked instance:\n{log[-3000:]}"
    assert any("fmi3InstantiateCoSimulation" in rec for rec in found), found
