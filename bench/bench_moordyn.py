#!/usr/bin/env python
"""Benchmark: catenaria against MoorDyn v2 on a stiff mooring line released from slack (issue #10).

Not a test: it asserts nothing, it prints tables. Everything is measured in
one process (the large catenaria runs in child processes, to read their
peak memory), after warm-up runs, with medians over repeats.

The case: l = 100 m between two fixed points at equal height 80 m apart,
w = 500 N/m (g = 9.81, lam = w / g), EA = 5e7 N, released at rest from the
straight slack segment between the supports, tension-only
(``compression = "slack"``), damped until it settles.

* catenaria: the public API (``load_case`` with a dict, ``simulate``), default
  damping (relative to the case), ``run.stop_when_settled``, outputs (= settle
  checks) every 0.15 sqrt(l/g); the straight-start table runs
  ``run.method = "settle"`` (``--method``; the snaps captured by backward
  Euler, issue #19) and, up to ``--auto-up-to`` N, ``"auto"`` beside it (the
  snaps located and resolved to the tolerance) with the ratio of the two.
* MoorDyn (PyPI ``moordyn``, the ``bench`` extra): the same line in air, created
  at 0.999 x chord and lengthened to l with ``SetLineUnstretchedLength``, RK4
  at dt = 0.7 dl / c (c = sqrt(EA / lam)), stepped in chunks of
  0.15 sqrt(l/g); damped by its own means: internal damping BA given as the
  damping ratio of the grid-scale axial mode (MoorDyn's negative-BA formula,
  BA = zeta dl sqrt(EA lam), evaluated for the final dl), and drag. In air
  (water density 0) MoorDyn has no drag, and BA alone leaves the nearly
  inextensional swing undamped (measured: still 1.8 m/s after 400 s), so
  the line sits in a fluid of air's density with its mass raised by the
  displaced air (net weight exactly w, added mass 0): only the drag
  parameter rho Cd d is tuned. The tuning scan at N = 50 is printed and the
  fastest-settling stable setting is used for every N. Settled when the
  node speeds stay below 1e-5 sqrt(g l) and the end tension changes by less
  than 1e-4 (relative) over five chunks. Also measured: the time MoorDyn takes
  to come within ``NEAR`` = 1e-4 l of its own final state (every node, and
  for good: the first chunk from which every later one is that close), and
  its wall time to get there: the settle target of issue #19 compares
  catenaria's settle with that.

Per N: wall seconds to settle, the settled shape's largest node distance to
the closed form (``catenaria.solve_static``, same nodes) / l, steps, the
ratio MoorDyn / catenaria; the parabola-start rows; redistribution vs
elastic cost at equal N; wall-time exponents over N = 400..3200; peak
memory (child processes); the band / sparse linear-solver crossover.
``--anatomy N`` splits one catenaria run by integrator (simulated span,
steps, wall of each) and by time window.

Run::

    .venv/bin/python bench/bench_moordyn.py                 # everything (long)
    .venv/bin/python bench/bench_moordyn.py --quick         # MoorDyn N = 50, catenaria up to 800
    .venv/bin/python bench/bench_moordyn.py --sizes 400 800 1600 3200 --md-sizes --no-parabola  # the settle only
    .venv/bin/python bench/bench_moordyn.py --profile 200   # cProfile of one catenaria run
    .venv/bin/python bench/bench_moordyn.py --anatomy 200   # where its steps go: time windows, snaps
"""

from __future__ import annotations

import argparse
import cProfile
import json
import math
import os
import platform
import pstats
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import catenaria as cat

sys.path.insert(0, str(Path(__file__).resolve().parent))
from moordyn_driver import CHORD, EA, G, L, LAM, W, moordyn_dt, open_line  # noqa: E402

CHUNK = 0.15 * math.sqrt(L / G)
V_SETTLE = 1e-5 * math.sqrt(G * L)
T_MAX = 600.0  # simulated seconds before a run counts as not settled
NEAR = 1e-4  # MoorDyn's 'near its final state': every node within NEAR l of it
MD_SIZES, CAT_SIZES = (50, 100, 200), (50, 100, 200, 400, 800, 1600, 3200)
FIT_FROM = 400
MD_SCAN = [(1.0, 1.0), (1.0, 3.0), (0.5, 5.0), (1.0, 5.0), (1.0, 10.0)]  # (zeta, rho Cd d [kg/m^2])


# ------------------------------------------------------------------ catenaria
def catenaria_case(N: int, shape: str = "straight", model: str = "elastic", compression: str = "slack",
                   **run) -> cat.Case:
    string = {"model": model, "length": L, "density": LAM, "stiffness": EA}
    if model == "elastic":
        string["compression"] = compression
    return cat.load_case({
        "title": f"bench_moordyn {model} {shape} N={N}",
        "string": string,
        "gravity": {"g": G},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]}, "b": {"kind": "fixed", "position": [CHORD, 0.0]}},
        "mesh": {"segments": N},
        "initial": {"shape": shape},
        "run": {"t_end": T_MAX, "output_interval": CHUNK, "stop_when_settled": True, **run},
    })


def closed_form(N: int) -> np.ndarray:
    """Closed-form node positions (x, z) of the elastic catenary on the uniform mesh."""
    return cat.solve_static(catenaria_case(N)).position


def shape_distance(xz: np.ndarray, N: int) -> float:
    return float(np.max(np.linalg.norm(xz - closed_form(N), axis=1))) / L


def run_catenaria(N: int, shape: str = "straight", model: str = "elastic", **run) -> dict:
    case = catenaria_case(N, shape, model, **run)
    t0, c0 = time.perf_counter(), time.process_time()
    res = cat.simulate(case, None, progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ds = res.dataset()
    xz = np.column_stack([ds.x.values[-1], ds.z.values[-1]])
    return dict(wall=wall, cpu=cpu, steps=int(res.stats["solver_steps"]), res_calls=int(res.stats["solver_residual_calls"]),
                status=res.status, t=res.t_final, dist=shape_distance(xz, N),
                settle_t=res.settle_time if res.settle_time is not None else math.nan,
                spans=res.stats.get("solver_method_spans", ""), xz=xz.tolist())


def run_child(N: int, shape: str, model: str = "elastic", **run) -> dict:
    """One catenaria run in a child process: the same numbers plus its peak resident memory."""
    cmd = [sys.executable, __file__, "--child", json.dumps(dict(N=N, shape=shape, model=model, run=run))]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# -------------------------------------------------------------------- MoorDyn
def run_moordyn(N: int, zeta: float, kd: float, workdir: Path, t_max: float | None = None) -> dict:
    t_max = T_MAX if t_max is None else t_max
    dt = moordyn_dt(N)
    t0, c0 = time.perf_counter(), time.process_time()
    speeds, tensions, status, xz = [], [], "not settled", None
    history = []  # (t, wall, positions) per chunk: when did it come near its own final state
    with open_line(N, zeta, kd, workdir) as md:
        try:
            while md.t < t_max:
                md.step(CHUNK)
                history.append((md.t, time.perf_counter() - t0, md.positions_xz()))
                speeds.append(md.max_speed())
                tensions.append(md.end_tension())
                if len(speeds) > 5 and max(speeds[-6:]) < V_SETTLE and \
                        max(tensions[-6:]) - min(tensions[-6:]) < 1e-4 * tensions[-1]:
                    status = "settled"
                    break
        except RuntimeError as err:  # MoorDyn's explicit scheme blew up (NaN)
            status = f"failed ({err})"
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        t = md.t
        if not status.startswith("failed"):
            xz = md.positions_xz()
    t_near = wall_near = math.nan
    if xz is not None and history:
        far = [float(np.max(np.linalg.norm(p - xz, axis=1))) > NEAR * L for _, _, p in history]
        k = len(far) - next((i for i, f in enumerate(reversed(far)) if f), len(far))  # first of the last run of near
        t_near, wall_near = history[k][0], history[k][1]
    return dict(wall=wall, cpu=cpu, steps=int(round(t / dt)), status=status, t=t,
                dist=shape_distance(xz, N) if xz is not None else math.nan, t_near=t_near, wall_near=wall_near)


# ------------------------------------------------------------------- helpers
def median_run(fn, repeats: int) -> dict:
    runs = [fn() for _ in range(repeats)]
    out = dict(runs[-1])
    out["wall"] = statistics.median(r["wall"] for r in runs)
    out["cpu"] = statistics.median(r["cpu"] for r in runs)
    out["repeats"] = repeats
    return out


def slope(ns, ws) -> float:
    return float(np.polyfit(np.log(np.asarray(ns, float)), np.log(np.asarray(ws, float)), 1)[0])


def header(args, title: str | None = None, case_lines: list[str] | None = None) -> None:
    """The machine, versions and command lines every benchmark table starts with."""
    import moordyn
    import sksundae
    from importlib.metadata import version

    cpu = "?"
    try:
        cpu = next(x.split(":", 1)[1].strip() for x in Path("/proc/cpuinfo").read_text().splitlines()
                   if x.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print("=" * 110)
    print(title or "bench_moordyn: stiff mooring line released from slack, catenaria (IDA) vs MoorDyn v2 (RK4)")
    print("=" * 110)
    print(f"case     : l = {L:g} m, chord {CHORD:g} m, w = {W:g} N/m, g = {G}, EA = {EA:g} N, compression slack,")
    for line in case_lines if case_lines is not None else [
            f"released from the straight segment; settle checks every {CHUNK:.4g} s (0.15 sqrt(l/g));",
            f"MoorDyn settled: speeds < {V_SETTLE:.3g} m/s and end tension within 1e-4 over 5 chunks;",
            f"runs stop at t = {T_MAX:g} s (then 'not settled')"]:
        print(f"           {line}")
    print(f"machine  : {platform.platform()}, python {platform.python_version()}, CPU {cpu}, nproc {os.cpu_count()},"
          f" load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"versions : numpy {np.__version__}, scikit-sundae {sksundae.__version__}, moordyn {version('moordyn')}, "
          f"catenaria {cat.__version__}")
    print(f"command  : {' '.join([os.path.relpath(sys.executable), os.path.relpath(sys.argv[0]), *sys.argv[1:]])}")
    print()


# ---------------------------------------------------------------------- parts
def tune_moordyn(workdir: Path) -> tuple[float, float]:
    print(f"--- MoorDyn damping scan at N = 50 (zeta = BA damping ratio of the grid mode, kd = rho Cd d kg/m^2) ---")
    best = None
    for zeta, kd in MD_SCAN:
        r = run_moordyn(50, zeta, kd, workdir)
        print(f"  zeta {zeta:<4g} kd {kd:<4g}: {r['status']:<12.40} t = {r['t']:7.1f} s  wall {r['wall']:7.2f} s", flush=True)
        if r["status"] == "settled" and (best is None or r["t"] < best[0]):
            best = (r["t"], zeta, kd)
    if best is None:
        print("  no setting settled within t_max; using the last stable one")
        return MD_SCAN[1]
    print(f"  fastest settling: zeta {best[1]:g}, kd {best[2]:g} (t = {best[0]:.1f} s)\n")
    return best[1], best[2]


def compare(args, workdir: Path, md_sizes, cat_sizes) -> dict:
    zeta, kd = tune_moordyn(workdir) if md_sizes else (None, None)
    method = args.method
    run_catenaria(50, method=method)  # warm-up: imports, netCDF, caches
    run_catenaria(50)
    rows = {}
    print(f"--- straight (slack) start: catenaria run.method = {method!r} ---")
    print(f"{'N':>5} | {'MoorDyn s':>9} {'status':>11} {'t':>6} {'steps':>8} {'dist/l':>8} {'near s':>7} {'t near':>6} "
          f"| {'catenaria s':>11} {'status':>8} {'t':>6} {'settle':>6} {'steps':>6} {'dist/l':>8} {'peak MB':>8} | "
          f"{'MD/cat':>7} {'near/cat':>8}")
    print(f"{'':>5}   ('near s', 't near': MoorDyn's wall and simulated time to come within {NEAR:g} l of its own "
          "final state for good; 'near/cat' = that wall / catenaria's wall to settle)")
    for N in cat_sizes:
        reps = args.repeats or (3 if N <= 200 else 1)
        if N >= args.child_from:
            c = run_child(N, "straight", method=method)
        else:
            c = median_run(lambda: run_catenaria(N, method=method), reps)
        if method != "auto" and N <= args.auto_up_to:
            a = run_child(N, "straight") if N >= args.child_from else median_run(lambda: run_catenaria(N), reps)
            c["auto"] = a
        m = median_run(lambda: run_moordyn(N, zeta, kd, workdir), args.md_repeats) if N in md_sizes else None
        rows[N] = (m, c)
        md = (f"{m['wall']:>9.2f} {m['status'][:11]:>11} {m['t']:>6.1f} {m['steps']:>8} {m['dist']:>8.1e} "
              f"{m['wall_near']:>7.2f} {m['t_near']:>6.1f}" if m
              else f"{'':>9} {'':>11} {'':>6} {'':>8} {'':>8} {'':>7} {'':>6}")
        # a MoorDyn run that did not settle by T_MAX gives a lower bound of the ratio
        ratio = (('' if m['status'] == 'settled' else '>') + f"{m['wall'] / c['wall']:.1f}").rjust(7) if m else " " * 7
        # not settled and never near its last state before t_max: a lower bound as well
        near = ((">" if m["status"] != "settled" and m["t_near"] >= m["t"] - 1e-9 else "")
                + f"{m['wall_near'] / c['wall']:.1f}").rjust(8) if m else " " * 8
        peak = f"{c['peak_mb']:>8.0f}" if "peak_mb" in c else f"{'-':>8}"
        print(f"{N:>5} | {md} | {c['wall']:>11.2f} {c['status']:>8} {c['t']:>6.1f} {c.get('settle_t', math.nan):>6.1f} "
              f"{c['steps']:>6} {c['dist']:>8.1e} {peak} | {ratio} {near}   [{c.get('spans', '')}]", flush=True)
        if "auto" in c:
            a = c["auto"]
            print(f"{'':>5}   'auto' (resolved): {a['wall']:.2f} s, {a['status']}, settle {a['settle_t']:.1f}, {a['steps']} steps, "
                  f"dist/l {a['dist']:.1e}, same shape to {float(np.max(np.abs(np.subtract(a['xz'], c['xz'])))) / L:.1e} l; "
                  f"auto / {method} = {a['wall'] / c['wall']:.1f}", flush=True)
    return rows


def parabola_and_models(args, cat_sizes) -> tuple[dict, dict]:
    print("\n--- parabola start (elastic, slack) and redistribution model (parabola, its springs carry compression) ---")
    print(f"{'N':>5} | {'elastic s':>9} {'status':>8} {'t':>6} {'steps':>6} {'dist/l':>8} {'peak MB':>8} | "
          f"{'redistr. s':>10} {'status':>8} {'steps':>6} | {'redistr/elastic':>15}")
    par, red = {}, {}
    for N in cat_sizes:
        reps = args.repeats or (3 if N <= 200 else 1)
        if N >= args.child_from:
            e, r = run_child(N, "parabola"), run_child(N, "parabola", "redistribution")
        else:
            e = median_run(lambda: run_catenaria(N, "parabola"), reps)
            r = median_run(lambda: run_catenaria(N, "parabola", "redistribution"), reps)
        par[N], red[N] = e, r
        peak = f"{e['peak_mb']:>8.0f}" if "peak_mb" in e else f"{'-':>8}"
        print(f"{N:>5} | {e['wall']:>9.2f} {e['status']:>8} {e['t']:>6.1f} {e['steps']:>6} {e['dist']:>8.1e} {peak} | "
              f"{r['wall']:>10.2f} {r['status']:>8} {r['steps']:>6} | {r['wall'] / e['wall']:>15.2f}", flush=True)
    return par, red


def exponents(rows: dict, par: dict) -> None:
    big = [N for N in rows if N >= FIT_FROM]
    if len(big) < 2:
        return
    print(f"\nwall-time exponent in N over N = {big[0]}..{big[-1]} (least squares of log wall vs log N):")
    print(f"  straight start: {slope(big, [rows[N][1]['wall'] for N in big]):.2f}   (target <= 1.5, issue #19)")
    for a, b in zip(big[:-1], big[1:]):
        print(f"    {a}..{b}: {slope([a, b], [rows[a][1]['wall'], rows[b][1]['wall']]):.2f} (wall), "
              f"{slope([a, b], [rows[a][1]['steps'], rows[b][1]['steps']]):.2f} (steps)")
    pb = [N for N in par if N >= FIT_FROM]
    if len(pb) >= 2:
        print(f"  parabola start: {slope(pb, [par[N]['wall'] for N in pb]):.2f}   (target <= 1.1)")
    mem = [(N, rows[N][1]["peak_mb"]) for N in big if "peak_mb" in rows[N][1]]
    if len(mem) >= 2:
        print(f"  peak memory   : {slope(*zip(*mem)):.2f} (child processes, ru_maxrss)")


def linsolver_crossover(sizes=(200, 800, 1600)) -> None:
    print("\n--- linear solver: band vs sparse (SuperLU_MT), parabola start, 8 s of motion, wall per step ---")
    print(f"{'N':>5} {'unknowns':>8} | {'band s':>7} {'steps':>6} {'ms/step':>8} | {'sparse s':>8} {'steps':>6} "
          f"{'ms/step':>8} | {'sparse/band per step':>20}")
    for N in sizes:
        out = {}
        for kind in ("band", "sparse"):
            out[kind] = run_catenaria(N, "parabola", linsolver=kind, t_end=8.0, stop_when_settled=False, method="ida")
        b, s = out["band"], out["sparse"]
        pb, ps = 1e3 * b["wall"] / b["steps"], 1e3 * s["wall"] / s["steps"]
        print(f"{N:>5} {6 * (N + 1):>8} | {b['wall']:>7.2f} {b['steps']:>6} {pb:>8.3f} | {s['wall']:>8.2f} "
              f"{s['steps']:>6} {ps:>8.3f} | {ps / pb:>20.2f}", flush=True)
    print("  ('auto' takes band while scikit-sundae's dense NEQ x NEQ template fits in 4 GiB of address space, "
          "N <= 3860 here; allocated without huge pages, only its band is resident)")


def profile(N: int) -> None:
    run_catenaria(50)
    prof = cProfile.Profile()
    prof.enable()
    r = run_catenaria(N)
    prof.disable()
    print(f"--- cProfile of the straight-start run at N = {N}: {r['steps']} steps, {r['res_calls']} residual calls,"
          f" status {r['status']} ---")
    pstats.Stats(prof).sort_stats("tottime").print_stats(12)


def anatomy(N: int) -> None:
    """Where the steps of the straight-start run go: per time window, and per slack -> taut snap.

    Instrumentation only: ``Chain.residual`` is wrapped to see every new time
    IDA evaluates at (a step attempt) and the segments' stretch there. A
    snap is a segment going from slack to taut between two successive
    accepted times (times that pass every earlier one), so retried attempts
    are not counted as snaps.
    """
    from catenaria import integrate
    from catenaria.discretisation.chain import Chain
    from catenaria.imex import phase, scheme

    walls = {"imex": 0.0, "ida": 0.0, "outputs": 0.0, "settle checks": 0.0}
    windows = []  # imex: (t from, t to, accepted, rejected, switches, wall) per call of the compiled stepper
    originals = (phase.run_phase, integrate._Run._phase, integrate._Run._emit, integrate.SettleTracker.update,
                 phase.ImexStepper.advance)

    def timed(fn, key):
        def call(*a, **k):
            w0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                walls[key] += time.perf_counter() - w0
        return call

    def advance(self, y, t, target, max_steps):
        before, w0 = self.stats.copy(), time.perf_counter()
        out = originals[4](self, y, t, target, max_steps)
        d = self.stats - before
        windows.append((t, out[0], d[scheme.STEPS], d[scheme.REJECTED], d[scheme.SWITCHES], time.perf_counter() - w0))
        return out

    phase.run_phase = timed(originals[0], "imex")
    integrate._Run._phase = timed(originals[1], "ida")
    integrate._Run._emit = timed(originals[2], "outputs")
    integrate.SettleTracker.update = timed(originals[3], "settle checks")
    phase.ImexStepper.advance = advance

    times, slack = [], []
    inner = Chain.residual

    def residual(self, t, y, yp, res):
        if not times or t != times[-1]:
            lay = self.layout
            r = lay.blocks(y)[:, lay.r]
            times.append(t)
            slack.append(np.linalg.norm(np.diff(r, axis=0), axis=1) < self.h)
        return inner(self, t, y, yp, res)

    Chain.residual = residual
    try:
        r = run_catenaria(N)
    finally:
        Chain.residual = inner
        (phase.run_phase, integrate._Run._phase, integrate._Run._emit, integrate.SettleTracker.update,
         phase.ImexStepper.advance) = originals
    print(f"--- integrators of the straight-start run at N = {N}: {r['spans']}; settled at t = {r['settle_t']:.2f}, "
          f"wall {r['wall']:.2f} s ---")
    print("  wall: " + ", ".join(f"{k} {v:.3f} s" for k, v in walls.items())
          + "  (outputs and settle checks inside both integrators' walls)")
    if windows:
        W = np.array(windows)
        print(f"  imex ({W[:, 2].sum():.0f} accepted, {W[:, 3].sum():.0f} rejected steps, {W[:, 4].sum():.0f} located "
              f"switches; {1e6 * W[:, 5].sum() / max(W[:, 2].sum() + W[:, 3].sum(), 1):.0f} us per attempt):")
        print(f"  {'window':>12} {'attempts':>9} {'per s':>8} {'switches':>8} {'wall s':>7} {'share':>6}")
        edges = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 8.0, max(8.0, float(W[-1, 1])) + 1.0]
        for a, b in zip(edges[:-1], edges[1:]):
            m = (W[:, 0] >= a) & (W[:, 0] < b)
            if m.any():
                n = W[m, 2].sum() + W[m, 3].sum()
                print(f"  {f'[{a:g}, {b:.3g})':>12} {n:>9.0f} {n / (b - a):>8.0f} {W[m, 4].sum():>8.0f} "
                      f"{W[m, 5].sum():>7.3f} {W[m, 5].sum() / W[:, 5].sum():>6.1%}")
    if not times or not r["spans"].startswith("ida"):  # the snap table below is for runs IDA takes from the release
        return
    t, S = np.array(times), np.array(slack)
    accepted = t >= np.maximum.accumulate(t)
    snaps = np.count_nonzero(S[accepted][:-1] & ~S[accepted][1:], axis=1)  # slack before, taut after
    snap_t = t[accepted][1:]
    print(f"--- anatomy of the straight-start run at N = {N}: {r['steps']} step attempts, {r['status']} at "
          f"t = {r['t']:.1f}, wall {r['wall']:.2f} s ---")
    print(f"{'window':>12} {'attempts':>9} {'share':>6} {'mean dt':>9} {'slack segs (median)':>20} {'snaps':>6} "
          f"{'attempts/snap':>13}")
    edges = [0.0, 1.0, 2.0, 3.0, 4.0, r["t"] + 1.0]
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t < b)
        n_snap = int(snaps[(snap_t >= a) & (snap_t < b)].sum())
        per = f"{m.sum() / n_snap:.0f}" if n_snap else "-"
        print(f"{f'[{a:g}, {b:.3g})':>12} {m.sum():>9} {m.sum() / t.size:>6.1%} {(b - a) / max(m.sum(), 1):>9.2e} "
              f"{np.median(S[m].sum(axis=1)) if m.any() else 0:>20.0f} {n_snap:>6} {per:>13}")
    print(f"  snaps in all: {snaps.sum()} ({snaps.sum() / N:.1f} per segment); attempts per snap over the run: "
          f"{t.size / max(snaps.sum(), 1):.0f}")


def child(spec: str) -> int:
    d = json.loads(spec)
    # warm-up as in the parent: the first run of a process loads the compiled kernels from numba's cache
    # (~1-2 s, measured: N = 800 took 3.4 s in a child against 0.63 s for N = 400 in the warm parent)
    run_catenaria(50, d["shape"], d["model"], **d["run"])
    r = run_catenaria(d["N"], d["shape"], d["model"], **d["run"])
    r["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux
    print(json.dumps(r))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="MoorDyn N = 50, catenaria N = 50..800")
    ap.add_argument("--sizes", type=int, nargs="+", help="catenaria sizes (default 50..3200; --quick 50..800)")
    ap.add_argument("--md-sizes", type=int, nargs="*",
                    help="MoorDyn sizes (default 50 100 200; --quick 50); none: catenaria only")
    ap.add_argument("--method", default="settle", choices=("settle", "auto", "imex", "ida"),
                    help="catenaria's run.method in the straight-start table (default 'settle')")
    ap.add_argument("--auto-up-to", type=int, default=800,
                    help="also run 'auto' (the resolved snaps) beside it up to this N (default 800)")
    ap.add_argument("--no-parabola", action="store_true",
                    help="skip the parabola / redistribution rows and the linear-solver section")
    ap.add_argument("--repeats", type=int, default=0, help="catenaria repeats (default 3 for N <= 200, 1 above)")
    ap.add_argument("--md-repeats", type=int, default=1, help="MoorDyn repeats (default 1: tens of seconds each)")
    ap.add_argument("--child-from", type=int, default=800, help="run catenaria in a child process from this N on")
    ap.add_argument("--profile", type=int, metavar="N", help="only cProfile one catenaria straight-start run")
    ap.add_argument("--anatomy", type=int, metavar="N",
                    help="only: where the straight-start run's steps go (time windows, slack -> taut snaps)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args.child)
    if args.profile:
        profile(args.profile)
        return 0
    if args.anatomy:
        anatomy(args.anatomy)
        return 0
    md_sizes, cat_sizes = ((50,), (50, 100, 200, 400, 800)) if args.quick else (MD_SIZES, CAT_SIZES)
    if args.sizes:
        cat_sizes = tuple(args.sizes)
    if args.md_sizes is not None:
        md_sizes = tuple(args.md_sizes)
    header(args)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_moordyn_") as tmp:
        rows = compare(args, Path(tmp), md_sizes, cat_sizes)
    par = {}
    if not args.no_parabola:
        par, _ = parabola_and_models(args, cat_sizes)
    exponents(rows, par)
    if not args.no_parabola:
        linsolver_crossover()
    print(f"\ntotal benchmark time: {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
