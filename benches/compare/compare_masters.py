#!/usr/bin/env python3
"""The same three-FMU study under our master, fmpy and libcosim, side by side (issue 8, item 2).

The study is studies/flagship.toml (rotor + pins + controller, closed loop, case "active-pins":
its FMUs, parameters, connections and record list) with `algorithm = "jacobi"`, no sweep and a
shorter horizon (default 2 s at 1 ms), written to a temporary file, so that all three masters run
the same algorithm: read every connected output, set every input, step every FMU, record.

- ours, in process: `cargo bench -p master --bench three_fmu` in its JSON mode (the master's step
  loop, and a hand loop over the same instances that times every fmi2DoStep: the FMUs' own cost);
- ours, CLI: `cosim run` on the study (whole process; its CSV is the trajectory compared);
- fmpy: a hand Jacobi loop over three `FMU2Slave` (batched get/set per source, destination and
  type, as ours; records the same variables every step);
- libcosim (libcosimpy): fixed-step execution, the slaves connected by value reference (its
  algorithm is Jacobi), a time-series observer on the recorded Real/Integer variables; run once
  unpinned and once pinned to one CPU (`taskset -c 0`), each in a subprocess.
fmpy and ours in process are also run pinned. Each timing is the minimum over `--reps` runs.

Master overhead per FMU per step = (loop time - time inside the FMUs' doStep) / (steps x 3), with
the doStep time measured once, in process (the same FMU binaries doing the same work: the
trajectories agree). By that definition the FMUs' own fmi2Get/fmi2Set time counts as overhead.

Also: peak memory (`/usr/bin/time -v` max RSS) of the 64-case sweep benches/sweep64.toml with
--jobs 2 (and its wall time with 1 and 2 jobs), and of one flagship run (Gauss-Seidel, as in the
study) at 20 s and 60 s simulated.

    /tmp/venv/bin/python benches/compare/compare_masters.py            # ~2 min
    /tmp/venv/bin/python benches/compare/compare_masters.py --stop 4 --reps 3

Run on demand, not in CI. Needs cargo, taskset, /usr/bin/time, fmpy and libcosimpy.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FMUS = ("rotor", "pins", "controller")
# Compared trajectories (the brief: rotor.x, rotor.omega, pins protrusion, controller command).
COMPARE = ["rotor.x", "rotor.omega", "pins.pin[1].protrusion", "pins.pin[2].protrusion",
           "pins.pin[3].protrusion", "pins.pin[4].protrusion", "controller.command"]


def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, **kw)


# --------------------------------------------------------------------------- the study

def jacobi_variant(stop, fmu_dir, algorithm="jacobi", keep_sweep=False):
    """flagship.toml with the given algorithm and stop, FMU paths into fmu_dir, no sweep."""
    out = []
    for line in (ROOT / "studies/flagship.toml").read_text().splitlines():
        s = line.lstrip()
        if s.startswith("[sweep]") and not keep_sweep:
            break
        if s.startswith("order =") and algorithm == "jacobi":
            continue
        if s.startswith("stop ="):
            line = f"stop = {stop!r}"
        elif s.startswith("algorithm =") and algorithm == "jacobi":
            line = 'algorithm = "jacobi"'
        line = re.sub(r'"\.\./target/fmu/(\w+)\.fmu"', lambda m: json.dumps(str(Path(fmu_dir) / f"{m.group(1)}.fmu")), line)
        out.append(line)
    return "\n".join(out) + "\n"


def load_study(path):
    st = tomllib.loads(Path(path).read_text())
    conns = [(k, v) for k, vs in st["connections"].items() for v in (vs if isinstance(vs, list) else [vs])]
    return st, conns


def split(name):
    inst, var = name.split(".", 1)
    return inst, var


# --------------------------------------------------------------------------- fmpy worker

def worker_fmpy(study_path, reps, grid="ours"):
    import fmpy
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    st, conns = load_study(study_path)
    ex = st["experiment"]
    stop, h = float(ex["stop"]), float(ex["step"])
    n = int(round(stop / h))
    mds, dirs = {}, {}
    for name, f in st["fmu"].items():
        mds[name] = read_model_description(f["path"])
        dirs[name] = fmpy.extract(f["path"])
    var = {name: {v.name: v for v in md.modelVariables} for name, md in mds.items()}

    # Connections batched per (source, destination, type) in first-appearance order, as ours.
    groups = {}
    for a, b in conns:
        (si, sv), (di, dv) = split(a), split(b)
        ty = var[si][sv].type
        groups.setdefault((si, di, ty), ([], []))
        groups[(si, di, ty)][0].append(var[si][sv].valueReference)
        groups[(si, di, ty)][1].append(var[di][dv].valueReference)
    record = st["record"]["variables"]
    rec_groups = {}
    for r in record:
        i, v = split(r)
        rec_groups.setdefault((i, var[i][v].type), []).append(var[i][v].valueReference)

    def run(timed_dosteps=False):
        sl = {}
        for name in st["fmu"]:
            md = mds[name]
            s = FMU2Slave(guid=md.guid, unzipDirectory=dirs[name],
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
            s.instantiate()
            s.setupExperiment(startTime=0.0, stopTime=stop)
            for k, val in st["fmu"][name].get("parameters", {}).items():
                v = var[name][k]
                {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[v.type]([v.valueReference], [val])
            sl[name] = s
        get = {n_: {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean} for n_, s in sl.items()}
        put = {n_: {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean} for n_, s in sl.items()}
        for s in sl.values():
            s.enterInitializationMode()
        for _ in range(len(sl) + 1):  # a cycle: repeat until settled (bounded as ours)
            for (si, di, ty), (svr, dvr) in groups.items():
                put[di][ty](dvr, get[si][ty](svr))
        for s in sl.values():
            s.exitInitializationMode()
        glist = [(get[si][ty], svr, put[di][ty], dvr) for (si, di, ty), (svr, dvr) in groups.items()]
        rlist = [(get[i][ty], vrs) for (i, ty), vrs in rec_groups.items()]
        slaves = list(sl.values())
        rows = []
        in_step = 0.0
        pc = time.perf_counter
        t = 0.0
        t0 = pc()
        h_ns = int(round(h * 1e9))
        for k in range(1, n + 1):
            # ours and fmpy: start + k h. libcosim: integer nanoseconds, converted as
            # std::chrono::duration_cast<duration<double>> does (count / 1e9).
            t_next = k * h if grid == "ours" else (k * h_ns) / 1e9
            vals = [g(svr) for g, svr, _, _ in glist]
            for (_, _, p, dvr), v in zip(glist, vals):
                p(dvr, v)
            step = t_next - t
            if timed_dosteps:
                for s in slaves:
                    a = pc()
                    s.doStep(t, step)
                    in_step += pc() - a
            else:
                for s in slaves:
                    s.doStep(t, step)
            row = [t_next]
            for g, vrs in rlist:
                row.extend(g(vrs))
            rows.append(row)
            t = t_next
        loop = pc() - t0
        for s in slaves:
            s.terminate()
            s.freeInstance()
        return loop, in_step, rows

    times = []
    rows = None
    for _ in range(reps):
        loop, _, rows = run()
        times.append(loop)
    _, in_step, _ = run(timed_dosteps=True)
    cols = [x for (i, ty) in rec_groups for x in record if split(x)[0] == i and var[i][split(x)[1]].type == ty]
    traj = {c: [r[1 + cols.index(c)] for r in rows] for c in COMPARE}
    traj["time"] = [r[0] for r in rows]
    for d in dirs.values():
        shutil.rmtree(d, ignore_errors=True)
    return {"loop_s": times, "python_timed_dostep_s": in_step, "steps": n, "traj": traj}


# --------------------------------------------------------------------------- libcosim worker

def worker_libcosim(study_path, reps):
    from fmpy import read_model_description
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    st, conns = load_study(study_path)
    ex = st["experiment"]
    stop, h = float(ex["stop"]), float(ex["step"])
    n = int(round(stop / h))
    h_ns = int(round(h * 1e9))
    mds = {name: read_model_description(f["path"]) for name, f in st["fmu"].items()}
    var = {name: {v.name: v for v in md.modelVariables} for name, md in mds.items()}
    vtype = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER,
             "Boolean": CosimVariableType.BOOLEAN}

    def run():
        ex_ = CosimExecution.from_step_size(step_size=h_ns)
        idx = {}
        for name, f in st["fmu"].items():
            idx[name] = ex_.add_local_slave(CosimLocalSlave(fmu_path=f["path"], instance_name=name))
            for k, val in f.get("parameters", {}).items():
                v = var[name][k]
                {"Real": ex_.real_initial_value, "Integer": ex_.integer_initial_value,
                 "Boolean": ex_.boolean_initial_value}[v.type](idx[name], v.valueReference, val)
        for a, b in conns:
            (si, sv), (di, dv) = split(a), split(b)
            va, vb = var[si][sv], var[di][dv]
            if va.type == "Integer":
                # libcosimpy 0.0.6's connect_integer_variables calls a misspelt attribute; call
                # the C function it wraps (cosim_execution_connect_integer_variables) directly.
                ok = ex_._CosimExecution__connect_int_variables(
                    ex_._CosimExecution__ptr, idx[si], va.valueReference, idx[di], vb.valueReference)
            else:
                f = {"Real": ex_.connect_real_variables, "Boolean": ex_.connect_boolean_variables}[va.type]
                ok = f(idx[si], va.valueReference, idx[di], vb.valueReference)
            assert ok == 0, f"libcosim refused the connection {a} -> {b}"
        obs = CosimObserver.create_time_series()
        ex_.add_observer(obs)
        observed = []
        for r in st["record"]["variables"]:
            i, v = split(r)
            ty = var[i][v].type
            if ty in ("Real", "Integer"):  # the time-series observer has no Boolean samples
                obs.start_time_series(idx[i], var[i][v].valueReference, vtype[ty])
                observed.append(r)
        pc = time.perf_counter
        t0 = pc()
        assert ex_.step(1)  # the first step initializes the execution
        t1 = pc()
        assert ex_.step(n - 1)
        t2 = pc()
        traj = {}
        for c in COMPARE:
            i, v = split(c)
            ty = var[i][v].type
            get = obs.time_series_real_samples if ty == "Real" else obs.time_series_integer_samples
            tp, stp, vals = get(idx[i], var[i][v].valueReference, from_step=1, sample_count=n)
            traj[c] = list(vals)
            traj["time"] = [x * 1e-9 for x in tp]
        # Loop time: the n - 1 steps after the initializing one, scaled to n steps.
        return (t2 - t1) * n / (n - 1), t1 - t0, len(observed), traj

    times, first = [], []
    for _ in range(reps):
        loop, f, nobs, traj = run()
        times.append(loop)
        first.append(f)
    return {"loop_s": times, "init_and_first_step_s": first, "observed": nobs, "steps": n, "traj": traj}


# --------------------------------------------------------------------------- helpers

def run_worker(kind, study, reps, pinned, grid="ours"):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    cmd = [sys.executable, __file__, "--worker", kind, "--study", str(study), "--reps", str(reps), "--json", out,
           "--grid", grid]
    if pinned:
        cmd = ["taskset", "-c", "0"] + cmd
    sh(cmd)
    r = json.loads(Path(out).read_text())
    os.unlink(out)
    return r


def ours_inproc(study, reps, pinned):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    env = dict(os.environ, COSIM_STUDY=str(study), COSIM_MASTERS_JSON=out, COSIM_REPS=str(max(reps, 5)))
    exe = bench_exe()
    cmd = ([ "taskset", "-c", "0"] if pinned else []) + [exe, "--bench"]
    p = subprocess.run(cmd, env=env, cwd=ROOT / "master", stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"three_fmu bench failed:\n{p.stderr[-3000:]}")
    r = json.loads(Path(out).read_text())
    os.unlink(out)
    return r


_BENCH = None


def bench_exe():
    global _BENCH
    if _BENCH is None:
        p = sh(["cargo", "bench", "-p", "master", "--bench", "three_fmu", "--no-run", "--message-format=json"],
               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        for line in p.stdout.splitlines():
            m = json.loads(line)
            if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "three_fmu" and m.get("executable"):
                _BENCH = m["executable"]
        assert _BENCH, "three_fmu bench executable not found"
    return _BENCH


def read_csv(path):
    import csv
    with open(path) as f:
        r = csv.DictReader(f)
        rows = list(r)
    return {k: [float(x[k]) for x in rows] for k in rows[0]}


def deviation(a, b):
    """max |a - b|, and that relative to max |b| (the trajectory's scale)."""
    d = max(abs(x - y) for x, y in zip(a, b))
    scale = max(abs(y) for y in b) or 1.0
    return d, d / scale


def max_rss(cmd):
    """Runs cmd under /usr/bin/time -v: (wall s, max RSS MiB)."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-2000:])
    kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    return wall, kb / 1024


def machine():
    cpu = next((l.split(":", 1)[1].strip() for l in Path("/proc/cpuinfo").read_text().splitlines()
                if l.startswith("model name")), "?")
    return {"nproc": os.cpu_count(), "cpu": cpu, "load_avg": os.getloadavg()}


# --------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stop", type=float, default=2.0, help="horizon of the three-FMU study, s (default 2)")
    ap.add_argument("--reps", type=int, default=5, help="repetitions per timing (minimum reported)")
    ap.add_argument("--no-memory", action="store_true", help="skip the memory and sweep measurements")
    ap.add_argument("--json", help="write all results here")
    ap.add_argument("--worker", choices=["fmpy", "libcosim"], help=argparse.SUPPRESS)
    ap.add_argument("--study", help=argparse.SUPPRESS)
    ap.add_argument("--grid", default="ours", help=argparse.SUPPRESS)
    args = ap.parse_args()

    if args.worker:
        if args.worker == "fmpy":
            r = worker_fmpy(args.study, args.reps, args.grid)
        else:
            r = worker_libcosim(args.study, args.reps)
        Path(args.json).write_text(json.dumps(r))
        return

    m = machine()
    print(f"machine: {m['nproc']} x {m['cpu']}, load average {m['load_avg'][0]:.2f}")
    if not all((ROOT / f"target/fmu/{f}.fmu").is_file() for f in FMUS):
        sh(["cargo", "xtask", "pack"], cwd=ROOT)
    sh(["cargo", "build", "--release", "-q", "-p", "master", "--bin", "cosim"], cwd=ROOT)
    cosim = str(ROOT / "target/release/cosim")
    bench_exe()

    tmp = Path(tempfile.mkdtemp(prefix="compare-masters-"))
    fmu_dir = tmp / "fmu"  # a private copy: the FMUs cannot change under a run
    fmu_dir.mkdir()
    for f in FMUS:
        shutil.copy(ROOT / f"target/fmu/{f}.fmu", fmu_dir)
    study = tmp / "flagship-jacobi.toml"
    study.write_text(jacobi_variant(args.stop, fmu_dir))
    res = {"machine": m, "stop": args.stop, "step": 1e-3}

    # ---- ours
    cli = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        sh([cosim, "run", str(study), "--out", str(tmp / "ours"), "-q"], stdout=subprocess.DEVNULL)
        cli.append(time.perf_counter() - t0)
    summ = json.loads((tmp / "ours/summary.json").read_text())
    ours_traj = read_csv(tmp / "ours/results.csv")
    res["ours_cli"] = {"process_wall_s": min(cli), "summary_wall_s": summ["wall_time_s"]}
    res["ours"] = ours_inproc(study, args.reps, pinned=False)
    res["ours_pinned"] = ours_inproc(study, args.reps, pinned=True)
    steps = res["ours"]["steps"]
    nf = len(res["ours"]["instances"])
    print(f"study: {study.name}: flagship connections, Jacobi, {args.stop:g} s at 1 ms = {steps} steps x {nf} FMUs")

    # ---- the others
    res["fmpy"] = run_worker("fmpy", study, args.reps, pinned=False)
    res["fmpy_pinned"] = run_worker("fmpy", study, args.reps, pinned=True)
    # fmpy on libcosim's communication points (integer ns): isolates the time grid's effect.
    res["fmpy_nsgrid"] = run_worker("fmpy", study, 1, pinned=False, grid="ns")
    res["libcosim"] = run_worker("libcosim", study, max(2, args.reps // 2), pinned=False)
    res["libcosim_pinned"] = run_worker("libcosim", study, max(2, args.reps // 2), pinned=True)

    # ---- agreement (ours from the CLI's CSV: same code as in process)
    print("\ntrajectory agreement on the 1 ms grid (max |diff|, and relative to the variable's max |value|):")
    agree = {}
    pairs = [("ours", "fmpy"), ("ours", "libcosim"), ("ours", "libcosim_pinned"),
             ("libcosim", "fmpy_nsgrid"), ("ours", "fmpy_nsgrid")]
    for ref, other in pairs:
        tr = res[other]["traj"]
        # ours has the initial row at t = 0; fmpy records from the first step; libcosim from step 0
        base = ours_traj if ref == "ours" else res[ref]["traj"]
        t_ours = base["time"]
        pos = {round(t * 1e6): k for k, t in enumerate(t_ours)}
        ks = [(pos.get(round(t * 1e6)), j) for j, t in enumerate(tr["time"])]
        ks = [(a, b) for a, b in ks if a is not None]
        key = f"{ref} vs {other}"
        agree[key] = {}
        for c in COMPARE:
            a = [base[c][i] for i, _ in ks]
            b = [tr[c][j] for _, j in ks]
            d, rel = deviation(b, a)
            agree[key][c] = (d, rel)
        print(f"  {key:28s} ({len(ks)} points): " +
              ", ".join(f"{c} {d:.2e} ({r:.1e})" for c, (d, r) in agree[key].items()))
    res["agreement"] = agree

    # ---- timings and overhead
    fmu_s = sum(res["ours"]["fmu_do_step_min_s"])
    fmu_pin = sum(res["ours_pinned"]["fmu_do_step_min_s"])
    print(f"\ntime inside the FMUs' doStep (in process, min of {res['ours']['reps']}): "
          + ", ".join(f"{n_} {s * 1e3:.2f} ms ({s / steps * 1e6:.2f} us/step)"
                      for n_, s in zip(res["ours"]["instances"], res["ours"]["fmu_do_step_min_s"]))
          + f"; total {fmu_s * 1e3:.2f} ms (pinned run: {fmu_pin * 1e3:.2f} ms)")
    rows = [
        ("ours (in process)", res["ours"]["system_run_min_s"], fmu_s),
        ("ours (in process, pinned)", res["ours_pinned"]["system_run_min_s"], fmu_pin),
        ("fmpy FMU2Slave loop", min(res["fmpy"]["loop_s"]), fmu_s),
        ("fmpy FMU2Slave loop, pinned", min(res["fmpy_pinned"]["loop_s"]), fmu_pin),
        ("libcosim", min(res["libcosim"]["loop_s"]), fmu_s),
        ("libcosim, pinned", min(res["libcosim_pinned"]["loop_s"]), fmu_pin),
    ]
    base_loop = rows[0][1]
    base_ov = (rows[0][1] - rows[0][2]) / (steps * nf)
    base_ov_pin = (rows[1][1] - rows[1][2]) / (steps * nf)
    print(f"\n{'master':30s} {'loop':>9s} {'us/step':>8s} {'overhead/FMU/step':>18s} {'loop ratio':>10s} {'overhead ratio':>14s}")
    table = {}
    for name, loop, fs in rows:
        ov = (loop - fs) / (steps * nf)
        base = base_ov_pin if "pinned" in name else base_ov
        table[name] = {"loop_s": loop, "us_per_step": loop / steps * 1e6, "overhead_per_fmu_step_s": ov,
                       "loop_ratio_vs_ours": loop / base_loop, "overhead_ratio_vs_ours": ov / base}
        print(f"{name:30s} {loop * 1e3:7.2f}ms {loop / steps * 1e6:8.2f} {ov * 1e9:15.0f} ns "
              f"{loop / base_loop:9.1f}x {ov / base:13.1f}x")
    print("(overhead ratios of pinned rows are against ours pinned)")
    o = res["ours"]
    print(f"ours, in-process breakdown (medians): FMUs' fmi2Get/Set for the connections "
          f"{o['fmu_transfer_get_set_median_s'] / steps * 1e9:.0f} ns/step, recording (System::sample) "
          f"{o['fmu_sample_get_median_s'] / steps * 1e9:.0f} ns/step, master bookkeeping "
          f"{o['bookkeeping_per_fmu_step_median_s'] * 1e9:.0f} ns per FMU step")
    print(f"ours, CLI (`cosim run`, whole process incl. unpacking, CSV of 27 columns): "
          f"{res['ours_cli']['process_wall_s'] * 1e3:.1f} ms; summary wall {res['ours_cli']['summary_wall_s'] * 1e3:.1f} ms")
    print(f"fmpy: time around its doStep calls (ctypes included) {res['fmpy']['python_timed_dostep_s'] * 1e3:.1f} ms; "
          f"libcosim: initialization + first step {min(res['libcosim']['init_and_first_step_s']) * 1e3:.1f} ms, "
          f"observed {res['libcosim']['observed']} of 27 recorded variables (no Boolean time series)")
    res["table"] = table

    # ---- sweep and memory
    if not args.no_memory:
        sweep = tmp / "sweep64.toml"
        sweep.write_text((ROOT / "benches/sweep64.toml").read_text()
                         .replace('"../target/fmu/rotor.fmu"', json.dumps(str(fmu_dir / "rotor.fmu"))))
        sw = {}
        for jobs in (1, 2):
            best = None
            for _ in range(3):
                wall, rss = max_rss([cosim, "run", str(sweep), "--jobs", str(jobs), "--out", str(tmp / f"sw{jobs}"), "-q"])
                best = (wall, rss) if best is None or wall < best[0] else best
            sw[jobs] = {"wall_s": best[0], "max_rss_mib": best[1]}
        sw["speedup"] = sw[1]["wall_s"] / sw[2]["wall_s"]
        print(f"\n64-case sweep (benches/sweep64.toml, `cosim run --jobs N`, min of 3): jobs 1 {sw[1]['wall_s']:.2f} s, "
              f"jobs 2 {sw[2]['wall_s']:.2f} s, speed-up {sw['speedup']:.2f}x; max RSS jobs 2 "
              f"{sw[2]['max_rss_mib']:.1f} MiB (jobs 1 {sw[1]['max_rss_mib']:.1f} MiB)")
        mem = {}
        for stop in (20.0, 60.0):
            p = tmp / f"flagship-{int(stop)}.toml"
            p.write_text(jacobi_variant(stop, fmu_dir, algorithm="gauss-seidel"))
            wall, rss = max_rss([cosim, "run", str(p), "--out", str(tmp / f"f{int(stop)}"), "-q"])
            csv_mb = (tmp / f"f{int(stop)}/results.csv").stat().st_size / 2**20
            mem[stop] = {"wall_s": wall, "max_rss_mib": rss, "csv_mib": csv_mb}
        print(f"single flagship run (Gauss-Seidel, 27 columns every 1 ms): 20 s simulated: max RSS "
              f"{mem[20.0]['max_rss_mib']:.1f} MiB ({mem[20.0]['wall_s']:.2f} s, CSV {mem[20.0]['csv_mib']:.1f} MiB); "
              f"60 s: {mem[60.0]['max_rss_mib']:.1f} MiB ({mem[60.0]['wall_s']:.2f} s, CSV {mem[60.0]['csv_mib']:.1f} MiB); "
              f"ratio {mem[60.0]['max_rss_mib'] / mem[20.0]['max_rss_mib']:.3f}")
        res["sweep"] = sw
        res["memory"] = mem

    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    if args.json:
        for k in ("fmpy", "fmpy_pinned", "fmpy_nsgrid", "libcosim", "libcosim_pinned"):
            res[k].pop("traj", None)
        Path(args.json).write_text(json.dumps(res, indent=1, default=str))
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
