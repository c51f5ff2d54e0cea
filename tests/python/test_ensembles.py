"""Ensembles of `cosim run` checked by independent code: the samples against their distributions
(scipy's Kolmogorov-Smirnov test), statistics.csv against numpy/scipy recomputed from sweep.csv,
sensitivity.csv against SALib on the same samples and outputs, the mean of an exactly known
ensemble against its integral, and the cases the same for any --jobs and --shard."""
import csv
import math
import pathlib
import subprocess

import numpy as np
import pytest
from scipy import stats
from SALib.analyze import sobol as salib_sobol

from conftest import ROOT, fmu_path

COSIM = ROOT / "target" / "release" / "cosim"


def cosim(*args, cwd):
    if not COSIM.exists():
        pytest.fail(f"{COSIM} is missing: build it with `cargo build --release -p master`")
    r = subprocess.run([str(COSIM), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def study(tmp_path, body, fmu="dahlquist", name="ens", stop=1.0):
    text = f'[experiment]\nstop = {stop}\nstep = 0.01\n[fmu.a]\npath = "{fmu_path(fmu)}"\n{body}'
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def ensemble(tmp_path, mode, samples, seed, random, record=(), parameters="", values="", out_dir="out", **kw):
    """A study of `samples` cases drawn by `mode` from `seed`: `random` is the body of its
    [sweep.random] table, `values` of [sweep.values] and `parameters` of [fmu.a.parameters] (each
    left out if empty); `record` lists the recorded variables, `out_dir` the output folder (none:
    the default), no trajectories. `kw` goes to `study`."""
    body = f"[fmu.a.parameters]\n{parameters}" if parameters else ""
    if record:
        body += "[record]\nvariables = [" + ", ".join(f'"{v}"' for v in record) + "]\n"
    body += "[output]\n" + (f'dir = "{out_dir}"\n' if out_dir else "") + "trajectories = false\n"
    body += f'[sweep]\nmode = "{mode}"\nsamples = {samples}\nseed = {seed}\n'
    body += f"[sweep.values]\n{values}" if values else ""
    return study(tmp_path, body + f"[sweep.random]\n{random}", **kw)


def floats(rows, col):
    # Events are written true/false, numbers in their shortest round-trip form.
    conv = {"true": 1.0, "false": 0.0}
    return np.array([conv[r[col]] if r[col] in conv else float(r[col]) for r in rows])


@pytest.mark.parametrize("mode", ["monte-carlo", "latin-hypercube"])
def test_samples_follow_their_distributions(tmp_path, mode):
    p = ensemble(tmp_path, mode, 2000, 1, """"a.k" = { uniform = [1.0, 2.0] }
"a.x0" = { normal = [1.0, 0.1], min = 0.85, max = 1.3 }
"a.u" = { lognormal = [-1.0, 0.5] }
"a.label" = { choice = ["p", "q", "r", "s"] }
""")
    cosim("run", p, "--jobs", "2", cwd=tmp_path)
    rows = read(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 2000 and all(r["status"] == "completed" for r in rows)
    k, x0, u = floats(rows, "a.k"), floats(rows, "a.x0"), floats(rows, "a.u")
    assert stats.kstest(k, stats.uniform(1.0, 1.0).cdf).pvalue > 1e-3
    a, b = (0.85 - 1.0) / 0.1, (1.3 - 1.0) / 0.1
    assert stats.kstest(x0, stats.truncnorm(a, b, loc=1.0, scale=0.1).cdf).pvalue > 1e-3
    assert x0.min() >= 0.85 and x0.max() <= 1.3
    assert stats.kstest(u, stats.lognorm(s=0.5, scale=math.exp(-1.0)).cdf).pvalue > 1e-3
    counts = [sum(r["a.label"] == f'"{c}"' for r in rows) for c in "pqrs"]
    assert stats.chisquare(counts).pvalue > 1e-3, counts
    if mode == "latin-hypercube":
        # One sample in each of the 2000 strata of k.
        assert sorted(np.floor((k - 1.0) * 2000).astype(int)) == list(range(2000))


def test_statistics_agree_with_numpy_and_scipy(tmp_path):
    # The rotor alone, started at random positions near the wall: a Boolean outcome (wall
    # contact at the end) with both values, and numbers.
    p = ensemble(tmp_path, "monte-carlo", 60, 3, """"a.x0" = { uniform = [0.0, 0.006] }
"a.vy0" = { normal = [0.0, 0.05] }
""", record=["a.r", "a.omega", "a.wall.contact"], parameters='"pin.count" = 0\n', fmu="rotor", stop=0.02)
    cosim("run", p, "--jobs", "2", cwd=tmp_path)
    rows = read(tmp_path / "out" / "sweep.csv")
    st = {r["output"]: r for r in read(tmp_path / "out" / "statistics.csv")}
    for col in ["final:a.r", "final:a.omega"]:
        x = floats(rows, col)
        s = st[col]
        assert int(s["n"]) == len(x)
        assert math.isclose(float(s["mean"]), x.mean(), rel_tol=1e-12, abs_tol=1e-300)
        assert math.isclose(float(s["std"]), x.std(ddof=1), rel_tol=1e-9)
        for q, name in [(0.05, "p05"), (0.5, "p50"), (0.95, "p95")]:
            assert math.isclose(float(s[name]), np.quantile(x, q), rel_tol=1e-12, abs_tol=1e-18), name
        assert float(s["min"]) == x.min() and float(s["max"]) == x.max()
        lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
        assert math.isclose(float(s["mean_lo"]), lo, rel_tol=1e-9) and math.isclose(float(s["mean_hi"]), hi, rel_tol=1e-9)
        assert s["p"] == ""
    hits = floats(rows, "final:a.wall.contact")
    k, n = int(hits.sum()), len(hits)
    assert 0 < k < n, "the ensemble should give both outcomes"
    e = st["final:a.wall.contact"]
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert math.isclose(float(e["p"]), k / n, rel_tol=1e-12)
    assert math.isclose(float(e["p_lo"]), ci.low, rel_tol=1e-9) and math.isclose(float(e["p_hi"]), ci.high, rel_tol=1e-9)
    assert e["mean"] == ""


def test_the_mean_of_an_exact_ensemble_is_inside_its_interval(tmp_path):
    # x(1) = e^-k for dx/dt = -k x, x(0) = 1; over k ~ U(1, 2) its mean is e^-1 - e^-2.
    p = ensemble(tmp_path, "monte-carlo", 400, 11, '"a.k" = { uniform = [1.0, 2.0] }\n', record=["a.x"])
    cosim("run", p, cwd=tmp_path)
    s = {r["output"]: r for r in read(tmp_path / "out" / "statistics.csv")}["final:a.x"]
    exact = math.exp(-1) - math.exp(-2)
    assert float(s["mean_lo"]) < exact < float(s["mean_hi"]), s
    rows = read(tmp_path / "out" / "sweep.csv")
    # And every case is the exact solution of its own k.
    for r in rows:
        assert math.isclose(float(r["final:a.x"]), math.exp(-float(r["a.k"])), rel_tol=1e-12)


def test_sobol_indices_agree_with_salib(tmp_path):
    # x(1) = x0 e^-k + u (1 - e^-k) / k: non-additive in all three inputs.
    p = ensemble(tmp_path, "sobol", 256, 2, """"a.k" = { uniform = [0.5, 3.0] }
"a.x0" = { uniform = [0.0, 2.0] }
"a.u" = { normal = [1.0, 0.5] }
""", record=["a.x"])
    cosim("run", p, "--jobs", "2", cwd=tmp_path)
    rows = read(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 256 * 5
    names = ["a.k", "a.x0", "a.u"]
    problem = {"num_vars": 3, "names": names, "bounds": [[0, 1]] * 3}
    y = floats(rows, "final:a.x")
    ref = salib_sobol.analyze(problem, y, calc_second_order=False, num_resamples=100, seed=1)
    ours = {r["parameter"]: r for r in read(tmp_path / "out" / "sensitivity.csv") if r["output"] == "final:a.x"}
    for i, n in enumerate(names):
        assert math.isclose(float(ours[n]["S1"]), ref["S1"][i], rel_tol=1e-9, abs_tol=1e-12), n
        assert math.isclose(float(ours[n]["ST"]), ref["ST"][i], rel_tol=1e-9, abs_tol=1e-12), n
        # Bootstrap intervals draw different resamples: the same size, not the same numbers.
        for c in ["S1_conf", "ST_conf"]:
            assert 0.5 < float(ours[n][c]) / ref[c][i] < 2.0, (n, c, ours[n][c], ref[c][i])


def test_cases_are_the_same_for_any_jobs_and_shards(tmp_path):
    p = ensemble(tmp_path, "latin-hypercube", 7, 9, """"a.k" = { uniform = [1.0, 2.0] }
"a.x0" = { perturb = 1e-3 }
""", record=["a.x"], values='"a.u" = [0.0, 0.5]\n', out_dir=None)
    cosim("run", p, "--jobs", "1", "--out", "j1", cwd=tmp_path)
    cosim("run", p, "--jobs", "2", "--out", "j2", cwd=tmp_path)
    whole = (tmp_path / "j1" / "sweep.csv").read_text()
    assert whole == (tmp_path / "j2" / "sweep.csv").read_text()
    lines = whole.splitlines()
    shard_rows = []
    for i in (1, 2, 3):
        cosim("run", p, "--shard", f"{i}/3", "--out", "sh", cwd=tmp_path)
        part = (tmp_path / "sh" / f"sweep-shard-{i}-of-3.csv").read_text().splitlines()
        assert part[0] == lines[0]
        shard_rows += part[1:]
    assert sorted(shard_rows, key=lambda l: int(l.split(",")[0])) == lines[1:]
    # 2 grid points x 7 samples; the grid point is the same draws (common random numbers).
    rows = read(tmp_path / "j1" / "sweep.csv")
    assert len(rows) == 14
    assert [r["a.k"] for r in rows[:7]] == [r["a.k"] for r in rows[7:]]
    st = read(tmp_path / "j1" / "statistics.csv")
    assert [r["a.u"] for r in st] == ["0", "0.5"] and all(r["n"] == "7" for r in st)
