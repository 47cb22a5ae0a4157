#!/usr/bin/env python
"""Benchmark: cost of a damped settling run versus the number of segments N.

Not a test: it asserts nothing, it prints tables. Everything is measured in
one process, after a warm-up run, with medians over repeats (the machine is
shared and noisy).

Part 1  elastic both-ends-fixed catenary (l = 1, supports (0, 0) and (0.5, 0),
        SE = 2, default damping, initial parabola, run.stop_when_settled,
        t_end = 100, output_interval = 1): per N the IDA steps, residual and
        Jacobian calls, wall time of ``simulate`` (netCDF output included),
        the median cost of one ``Chain.residual`` and ``Chain.jacobian_values``
        call timed alone on a representative state, and the wall-time
        exponent in N (least squares over all N and per consecutive pair).
Part 2  the same for the redistribution model (SE = 0.4, figure 7 of the
        paper) and the cost ratio redistribution / elastic per N.
Kernels  ``--kernels numpy compiled`` runs parts 1-2 with both ``run.kernels``
        interleaved (same repeats, same process) and prints the ratio
        numpy / compiled per model and N (wall, CPU, one call of each).
Part 3  IDA against scipy ``solve_ivp(method="BDF", jac_sparsity=...)`` on the
        same semi-discrete elastic system (right-hand side built from the
        Chain's own force functions), over the span IDA needed to settle.

Run::

    .venv/bin/python bench/bench_settle.py            # default, ~2-3 minutes
    .venv/bin/python bench/bench_settle.py --quick    # N = 50..400
    .venv/bin/python bench/bench_settle.py --sizes 100 200 --repeats 5
    .venv/bin/python bench/bench_settle.py --profile 400   # cProfile breakdown only
    .venv/bin/python bench/bench_settle.py --quick --kernels numpy compiled --ivp-sizes   # kernel ratio
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import platform
import pstats
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy
import scipy.sparse as sp
from scipy.integrate import solve_ivp

import catenaria
from catenaria.case import Case, load_case
from catenaria.discretisation.chain import Chain
from catenaria.discretisation.layout import StateLayout
from catenaria.initial import initial_positions
from catenaria.integrate import simulate
from catenaria.output import read_last_state

DEFAULT_SIZES = (50, 100, 200, 400, 800, 1600)
QUICK_SIZES = (50, 100, 200, 400)
MODELS = {"elastic": 2.0, "redistribution": 0.4}  # model -> SE
IVP_SIZES = (50, 100)
IVP_CAP = 120.0  # seconds


# --------------------------------------------------------------------- cases
LINSOLVER = "auto"  # set from --linsolver
KERNELS = "compiled"  # run.kernels of make_case (measure_settling sets it per run)


def make_case(N: int, model: str, t_end: float = 100.0, settle: bool = True) -> Case:
    return load_case({
        "title": f"bench_settle {model} N={N}",
        "string": {"model": model, "length": 1.0, "density": 1.0, "stiffness": MODELS[model]},
        "gravity": {"g": 1.0},
        "ends": {"a": {"kind": "fixed", "position": [0.0, 0.0]},
                 "b": {"kind": "fixed", "position": [0.5, 0.0]}},
        "mesh": {"segments": N},
        "initial": {"shape": "parabola"},
        "run": {"t_end": t_end, "output_interval": 1.0, "stop_when_settled": settle, "linsolver": LINSOLVER,
                "kernels": KERNELS},
    })


def run_ida(case: Case, path: Path) -> dict:
    c0, t0 = time.process_time(), time.perf_counter()
    res = simulate(case, path, overwrite=True, progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    s = res.stats
    return dict(wall=wall, cpu=cpu, solver_wall=s["solver_wall_time"], steps=s["solver_steps"],
                res_calls=s["solver_residual_calls"], jac_calls=s["solver_jacobian_calls"],
                status=res.status, t_final=res.t_final, path=res.path)


def _median_call_us(fn, target_batch_s: float = 0.01, batches: int = 15) -> float:
    """Median over batches of the mean CPU time of one call, in microseconds.

    Process CPU time, not wall time: on a shared machine the wall clock of a
    10 ms batch includes however long the process waited for a core.
    """
    clock = time.process_time
    fn()
    t0 = clock()
    n = 0
    while clock() - t0 < 0.005:
        fn()
        n += 1
    per = (clock() - t0) / n
    reps = max(1, int(target_batch_s / per))
    out = []
    for _ in range(batches):
        t0 = clock()
        for _ in range(reps):
            fn()
        out.append((clock() - t0) / reps)
    return 1e6 * statistics.median(out)


def time_kernels(case: Case) -> tuple[float, float]:
    """Median microseconds of one residual and one Jacobian-values call (initial state)."""
    chain = Chain.from_case(case)
    r, v, _ = initial_positions(case, chain.mesh)
    y, yp = chain.consistent_state(0.0, r, v)
    res = np.empty_like(y)
    cj = 1.0e3
    us_res = _median_call_us(lambda: chain.residual(0.5, y, yp, res))
    us_jac = _median_call_us(lambda: chain.jacobian_values(0.5, y, cj))
    return us_res, us_jac


# ------------------------------------------------------- solve_ivp reference
class ChainODE:
    """``u' = f(t, u)`` for the free nodes of the elastic chain, both ends held.

    ``u`` holds ``[r_i, v_i]`` of nodes 1..N-1, interleaved node by node; the
    end nodes sit at their supports. ``a = (internal + external forces) / m``
    from the Chain's own force functions. The per-node quadratures ``D`` and
    ``W`` of ``Chain.residual`` (dissipated energy, external work) are dropped:
    they do not feed back into the motion.
    """

    def __init__(self, chain: Chain) -> None:
        assert all(chain.held) and not chain.redistribution
        self.chain = chain
        self.dim = chain.dim
        self.n_free = chain.N - 1
        self.r = np.zeros((chain.N + 1, self.dim))
        self.v = np.zeros((chain.N + 1, self.dim))
        self.minv = 1.0 / chain.mass[1:-1, None]
        self.nfev = 0

    def state(self, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.concatenate([r[1:-1], v[1:-1]], axis=1).ravel()

    def unpack(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        U = u.reshape(self.n_free, 2 * self.dim)
        return U[:, : self.dim], U[:, self.dim:]

    def fun(self, t: float, u: np.ndarray) -> np.ndarray:
        self.nfev += 1
        ch, d = self.chain, self.dim
        U = u.reshape(self.n_free, 2 * d)
        r, v = self.r, self.v
        r[1:-1], v[1:-1] = U[:, :d], U[:, d:]
        for node, end in zip(ch.end_nodes, ch.ends):
            p, pv, _ = end.point(t)
            r[node], v[node] = p, pv
        seg = ch.segments(r, v)
        acc = (ch.internal_forces(seg) + ch.external_forces(t, r, v))[1:-1] * self.minv
        out = np.empty_like(U)
        out[:, :d] = U[:, d:]
        out[:, d:] = acc
        return out.ravel()

    def sparsity(self) -> sp.csr_matrix:
        n, p = self.n_free, 2 * self.dim
        tri = sp.diags([np.ones(n - 1), np.ones(n), np.ones(n - 1)], [-1, 0, 1])
        return sp.csr_matrix(sp.kron(tri, np.ones((p, p))))

    def atol(self, case: Case) -> np.ndarray:
        """The same absolute tolerances IDA gets (integrate._Solver)."""
        scale_v = math.sqrt(max(case.gravity.g * case.string.length, 1e-300)
                            + case.string.stiffness / case.string.density)
        a = np.empty((self.n_free, 2 * self.dim))
        a[:, : self.dim] = case.run.atol * case.string.length
        a[:, self.dim:] = case.run.atol * scale_v
        return a.ravel()


class _Timeout(Exception):
    pass


def run_ivp(case: Case, t_end: float, cap: float) -> dict:
    chain = Chain.from_case(case)
    ode = ChainODE(chain)
    r, v, _ = initial_positions(case, chain.mesh)
    y0, _ = chain.consistent_state(0.0, r, v)  # puts the end nodes on their supports
    B = chain.layout.blocks(y0)
    u0 = ode.state(B[:, chain.layout.r], B[:, chain.layout.v])
    start = time.perf_counter()
    last_t = [0.0]

    def fun(t, u):
        if time.perf_counter() - start > cap:
            raise _Timeout
        last_t[0] = max(last_t[0], t)
        return ode.fun(t, u)

    try:
        sol = solve_ivp(fun, (0.0, t_end), u0, method="BDF", rtol=case.run.rtol,
                        atol=ode.atol(case), jac_sparsity=ode.sparsity())
    except _Timeout:
        return dict(wall=time.perf_counter() - start, capped=True, t_reached=last_t[0],
                    nfev=ode.nfev)
    wall = time.perf_counter() - start
    r_end, v_end = ode.unpack(sol.y[:, -1])
    return dict(wall=wall, capped=False, success=sol.success, message=sol.message,
                steps=len(sol.t) - 1, nfev=sol.nfev, njev=sol.njev, nlu=sol.nlu,
                r=r_end, v=v_end, t_reached=float(sol.t[-1]))


# ------------------------------------------------------------------ printing
def slope(ns, ws) -> float:
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ws, float))
    return float(np.polyfit(x, y, 1)[0])


def header(args, sizes) -> None:
    cmd = " ".join(["cd", str(Path.cwd()), "&&", os.path.relpath(sys.executable), *[
        os.path.relpath(sys.argv[0]) if i == 0 else a for i, a in enumerate(sys.argv)]])
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        affinity = os.cpu_count()
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import sksundae
        sks = sksundae.__version__
    except Exception:
        sks = "?"
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    print("=" * 100)
    print("bench_settle: damped settling runs of the both-ends-fixed catenary, IDA (scikit-sundae), method of lines")
    print("=" * 100)
    print("case     : l = 1, lam = 1, g = 1, supports (0,0) and (0.5,0), default damping (drag 2, tau 0.2, eta 0.01),")
    print("           initial parabola, run.stop_when_settled = true, t_end = 100, output_interval = 1.0,")
    print(f"           rtol 1e-6, atol 1e-9 (scaled per variable), {LINSOLVER} linear solver, analytic Jacobian,")
    print(f"           run.kernels = {' and '.join(dict.fromkeys(args.kernels))}")
    print("           elastic SE = 2 ; redistribution SE = 0.4 (paper fig. 7)")
    print("measured : wall = time of simulate() (IDA + callbacks + settle checks + netCDF output), median over repeats;")
    print("           cpu = process CPU time of simulate() (all threads), median; wall/res us = wall / residual calls")
    print("           res us / jac us = CPU time of one Chain.residual / Chain.jacobian_values call timed alone on the")
    print("           initial state (median of 15 batches of ~10 ms); res % / jac % = calls * that cost / cpu")
    print(f"machine  : {platform.platform()}, python {platform.python_version()}, CPU {cpu}")
    print(f"           nproc {os.cpu_count()} (affinity {affinity}), load avg {load}")
    print(f"versions : numpy {np.__version__}, scipy {scipy.__version__}, scikit-sundae {sks}, catenaria {catenaria.__version__ if hasattr(catenaria, '__version__') else '?'}")
    env = {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    print("env      : " + ", ".join(f"{k}={v}" for k, v in env.items() if v is not None) if any(env.values()) else "env      : (no BLAS/OMP variables set)")
    print(f"sizes    : {list(sizes)}; repeats {args.repeats or '3 for N<=400, 1 above'}")
    print(f"command  : {cmd}")
    print()


def table(model: str, sizes, rows: dict) -> None:
    SE = MODELS[model]
    print(f"--- {model} (SE = {SE}) " + "-" * (80 - len(model)))
    print(f"{'N':>5} {'rep':>3} {'status':>8} {'t_end':>6} {'steps':>6} {'res':>6} {'jac':>5} {'wall s':>8} "
          f"{'min s':>7} {'cpu s':>7} {'wall/res us':>11} {'res us':>8} {'jac us':>8} {'res %':>6} {'jac %':>6}")
    for N in sizes:
        r = rows[N]
        wall = r["wall"]
        print(f"{N:>5} {r['repeats']:>3} {r['status']:>8} {r['t_final']:>6.2f} {r['steps']:>6} {r['res_calls']:>6} "
              f"{r['jac_calls']:>5} {wall:>8.3f} {r['wall_min']:>7.3f} {r['cpu']:>7.3f} "
              f"{1e6 * wall / r['res_calls']:>11.1f} {r['res_us']:>8.1f} {r['jac_us']:>8.1f} "
              f"{100 * r['res_calls'] * r['res_us'] * 1e-6 / r['cpu']:>6.1f} "
              f"{100 * r['jac_calls'] * r['jac_us'] * 1e-6 / r['cpu']:>6.1f}{'  *' if r['varied'] else ''}")
    if any(rows[N]["varied"] for N in sizes):
        print("  * step/call counts differed between repeats (median shown)")
    if len(sizes) >= 2:
        ws = [rows[N]["wall"] for N in sizes]
        pairs = ", ".join(f"{a}->{b}: {math.log(rows[b]['wall'] / rows[a]['wall']) / math.log(b / a):.2f}"
                          for a, b in zip(sizes[:-1], sizes[1:]))
        cs = [rows[N]["cpu"] for N in sizes]
        cpairs = ", ".join(f"{a}->{b}: {math.log(rows[b]['cpu'] / rows[a]['cpu']) / math.log(b / a):.2f}"
                           for a, b in zip(sizes[:-1], sizes[1:]))
        print(f"wall-time exponent in N (least squares over N = {sizes[0]}..{sizes[-1]}): {slope(sizes, ws):.2f}")
        print(f"  per pair: {pairs}")
        print(f"CPU-time exponent (less sensitive to other load on the machine): {slope(sizes, cs):.2f}")
        print(f"  per pair: {cpairs}")
        wr = [rows[N]["wall"] / rows[N]["res_calls"] for N in sizes]
        print(f"  exponent of wall per residual call: {slope(sizes, wr):.2f}; "
              f"of isolated residual: {slope(sizes, [rows[N]['res_us'] for N in sizes]):.2f}; "
              f"of isolated Jacobian: {slope(sizes, [rows[N]['jac_us'] for N in sizes]):.2f}")
    unsettled = [N for N in sizes if rows[N]["status"] != "settled"]
    if unsettled:
        print(f"  NOTE: N = {unsettled} did not settle (status != 'settled'): they ran to t_end = 100, so their wall")
        print("        covers a longer span than the settled ones (see the report: the settle test's")
        print("        acceleration criterion lies below the round-off floor ~ SE eps / (lam h^2) at large N).")
    print()


# --------------------------------------------------------------------- parts
def measure_settling(sizes, args, workdir: Path, kernel_choices=("compiled",)) -> dict:
    """Settling runs per kernels choice, model and N: ``results[kernels][model][N]``."""
    global KERNELS
    # warm-up: first calls pay imports, netCDF/HDF5 initialisation, caches (and numba's cache load)
    for KERNELS in kernel_choices:
        for model in MODELS:
            run_ida(make_case(50, model), workdir / f"warm_{model}.nc")
    repeats = {N: args.repeats or (3 if N <= 400 else 1) for N in sizes}
    runs = {(k, m, N): [] for k in kernel_choices for m in MODELS for N in sizes}
    # repeat loop outermost, models and kernels interleaved: slow drift of the machine's load
    # then spreads over all N, both models and both kernels instead of biasing a trend or a ratio
    for rep in range(max(repeats.values())):
        for N in sizes:
            if rep >= repeats[N]:
                continue
            for KERNELS in kernel_choices:
                for model in MODELS:
                    runs[KERNELS, model, N].append(run_ida(make_case(N, model), workdir / f"{KERNELS}_{model}_{N}.nc"))
                print(f"  [repeat {rep + 1}, N = {N}, {KERNELS}: elastic {runs[KERNELS, 'elastic', N][-1]['wall']:.2f} s, "
                      f"redistribution {runs[KERNELS, 'redistribution', N][-1]['wall']:.2f} s]", flush=True)
    results = {k: {m: {} for m in MODELS} for k in kernel_choices}
    for (KERNELS, model, N), rs in runs.items():
        row = {k: statistics.median(r[k] for r in rs)
               for k in ("wall", "cpu", "solver_wall", "steps", "res_calls", "jac_calls", "t_final")}
        for k in ("steps", "res_calls", "jac_calls"):
            row[k] = int(round(row[k]))
        row["wall_min"] = min(r["wall"] for r in rs)
        row["varied"] = len({(r["steps"], r["res_calls"], r["jac_calls"]) for r in rs}) > 1
        row["status"] = "/".join(sorted({r["status"] for r in rs}))
        row["repeats"] = repeats[N]
        row["path"] = rs[-1]["path"]
        row["res_us"], row["jac_us"] = time_kernels(make_case(N, model))
        results[KERNELS][model][N] = row
    KERNELS = kernel_choices[-1]
    print()
    return results


def kernels_ratio_table(sizes, results) -> None:
    """numpy / compiled per model and N (the same runs, interleaved)."""
    a, b = results["numpy"], results["compiled"]
    print("--- kernels: numpy / compiled (same case, same process, runs interleaved) " + "-" * 26)
    print(f"{'model':>15} {'N':>5} {'wall np':>8} {'wall cp':>8} {'wall':>6} {'cpu':>6} {'res us':>7} {'jac us':>7} "
          f"{'steps np/cp':>12} {'status':>18}")
    for model in MODELS:
        for N in sizes:
            x, y = a[model][N], b[model][N]
            print(f"{model:>15} {N:>5} {x['wall']:>8.3f} {y['wall']:>8.3f} {x['wall'] / y['wall']:>6.2f} "
                  f"{x['cpu'] / y['cpu']:>6.2f} {x['res_us'] / y['res_us']:>7.2f} {x['jac_us'] / y['jac_us']:>7.2f} "
                  f"{x['steps']:>6}/{y['steps']:<5} {x['status'] + '/' + y['status']:>18}")
    print()


def ratio_table(sizes, results) -> None:
    el, rd = results["elastic"], results["redistribution"]
    print("--- cost ratio redistribution / elastic (aim: within 1.5x) " + "-" * 40)
    print(f"{'N':>5} {'wall':>6} {'cpu':>6} {'steps':>6} {'res calls':>9} {'jac calls':>9} {'res us':>7} {'jac us':>7} "
          f"{'cpu/res-call':>12}  verdict (wall, cpu)")
    for N in sizes:
        w = rd[N]["wall"] / el[N]["wall"]
        c = rd[N]["cpu"] / el[N]["cpu"]
        per_call = (rd[N]["cpu"] / rd[N]["res_calls"]) / (el[N]["cpu"] / el[N]["res_calls"])
        verdict = ", ".join("ok" if x <= 1.5 else "ABOVE 1.5x" for x in (w, c))
        if rd[N]["status"] != el[N]["status"]:
            verdict += f" (status {rd[N]['status']} vs {el[N]['status']})"
        print(f"{N:>5} {w:>6.2f} {c:>6.2f} {rd[N]['steps'] / el[N]['steps']:>6.2f} "
              f"{rd[N]['res_calls'] / el[N]['res_calls']:>9.2f} {rd[N]['jac_calls'] / el[N]['jac_calls']:>9.2f} "
              f"{rd[N]['res_us'] / el[N]['res_us']:>7.2f} {rd[N]['jac_us'] / el[N]['jac_us']:>7.2f} {per_call:>12.2f}  {verdict}")
    le, lr = StateLayout(10, 2, False), StateLayout(10, 2, True)
    print(f"     (unknowns per node: elastic {le.per_node}, redistribution {lr.per_node}; "
          f"band half-widths {le.bandwidth()[0]} and {lr.bandwidth()[0]})")
    print()


def compare_ivp(ivp_sizes, args, workdir: Path) -> None:
    print("--- scipy solve_ivp(BDF, jac_sparsity) vs IDA on the same semi-discrete elastic system " + "-" * 12)
    print("ODE: u = [r_i, v_i] of the free nodes 1..N-1, r' = v, v' = (Chain.internal_forces + Chain.external_forces)/m,")
    print("     end nodes held at their supports. The per-node quadratures D, W that Chain.residual also carries")
    print("     (dissipated energy, external work: 2 of the 6 unknowns per node) are dropped: they do not feed back")
    print("     into the motion (IDA still integrates them and includes them in its error test).")
    print("     Same rtol and per-variable atol as IDA; solve_ivp gets a finite-difference Jacobian (grouped columns")
    print("     from jac_sparsity), IDA the analytic one. Span = [0, t_settle], t_settle = where the IDA settling run")
    print("     stopped. IDA = simulate() (incl. netCDF output every 1.0, settle checks); IDA and solve_ivp runs")
    print(f"     alternate, medians over repeats; solve_ivp capped at {args.ivp_cap:g} s.")
    print(f"{'N':>5} {'rep':>3} {'span':>6} {'IDA s':>7} {'steps':>6} {'ivp s':>8} {'steps':>6} {'nfev':>6} {'njev':>5} {'nlu':>5} "
          f"{'wall ivp/IDA':>12} {'cpu ivp/IDA':>11} {'max|dr|':>9} {'max|dv|':>9}")
    for N in ivp_sizes:
        case = make_case(N, "elastic")
        repeats = args.repeats or (3 if N <= 400 else 1)
        ida_runs, ivp_runs = [], []
        capped = None
        for _ in range(repeats):
            ida_runs.append(run_ida(case, workdir / f"ivpcmp_{N}.nc"))
            span = ida_runs[-1]["t_final"]
            c0 = time.process_time()
            out = run_ivp(case, span, args.ivp_cap)
            out["cpu"] = time.process_time() - c0
            if out["capped"]:
                capped = out
                break
            ivp_runs.append(out)
        ida_wall = statistics.median(r["wall"] for r in ida_runs)
        ida_cpu = statistics.median(r["cpu"] for r in ida_runs)
        ida = ida_runs[-1]
        if capped is not None:
            print(f"{N:>5} {len(ida_runs):>3} {span:>6.2f} {ida_wall:>7.3f} {ida['steps']:>6} "
                  f"{'>' + format(capped['wall'], '.1f'):>8} {'-':>6} {capped['nfev']:>6} {'-':>5} {'-':>5} "
                  f"{'>' + format(capped['wall'] / ida_wall, '.2f'):>12} {'-':>11}"
                  f"   (solve_ivp stopped at t = {capped['t_reached']:.3g} of {span:.3g}: the ratio is a lower bound)")
            continue
        ivp_wall = statistics.median(o["wall"] for o in ivp_runs)
        ivp_cpu = statistics.median(o["cpu"] for o in ivp_runs)
        out = ivp_runs[-1]
        last = read_last_state(ida["path"])
        assert abs(float(last["time"]) - out["t_reached"]) <= 1e-9 * max(1.0, span), (last["time"], out["t_reached"])
        dr = float(np.max(np.abs(out["r"] - np.asarray(last["position"], float)[1:-1])))
        dv = float(np.max(np.abs(out["v"] - np.asarray(last["velocity"], float)[1:-1])))
        flag = "" if out["success"] else f"  solve_ivp: {out['message']}"
        print(f"{N:>5} {repeats:>3} {span:>6.2f} {ida_wall:>7.3f} {ida['steps']:>6} {ivp_wall:>8.3f} {out['steps']:>6} "
              f"{out['nfev']:>6} {out['njev']:>5} {out['nlu']:>5} {ivp_wall / ida_wall:>12.2f} {ivp_cpu / ida_cpu:>11.2f} "
              f"{dr:>9.2e} {dv:>9.2e}{flag}")
    print("     max|dr|, max|dv|: largest difference of the final free-node positions / velocities, IDA (its output")
    print("     file) vs solve_ivp, at the same final time; compare with atol = 1e-9 and the settled speeds ~ 1e-10")
    print()


# ------------------------------------------------------------------- profile
def profile(N: int, model: str, workdir: Path) -> None:
    """cProfile one settling run and split its time into residual, Jacobian, output, IDA internals."""
    case = make_case(N, model)
    run_ida(make_case(50, model), workdir / "warm.nc")
    plain = run_ida(case, workdir / "plain.nc")
    prof = cProfile.Profile()
    prof.enable()
    run_ida(case, workdir / "prof.nc")
    prof.disable()
    st = pstats.Stats(prof)
    total = st.total_tt

    def cum(pattern_file: str, func: str) -> float:
        t = 0.0
        for (fname, _, fn), (cc, nc, tt, ct, callers) in st.stats.items():
            if fn == func and fname.endswith(pattern_file):
                t += ct
        return t

    def own(pattern_file: str, func: str) -> float:
        return sum(tt for (fname, _, fn), (cc, nc, tt, ct, callers) in st.stats.items()
                   if fn == func and fname.endswith(pattern_file))

    res = cum("chain.py", "residual")
    jac = cum("integrate.py", "_jacobian")
    jac_blocks = cum("chain.py", "jacobian_blocks")
    emit = cum("integrate.py", "_emit")
    diag = cum("chain.py", "diagnostics")
    settle = cum("chain.py", "static_residual")
    step_own = own("ida/_solver.py", "step")
    solver_init = cum("ida/_solver.py", "__init__")  # scikit-sundae's IDA creation
    writer = sum(cum("output.py", f) for f in ("__init__", "close", "set_attrs", "set_status"))
    start = cum("chain.py", "consistent_state") + cum("initial.py", "initial_positions")
    print(f"--- cProfile of one {model} settling run, N = {N} (plain wall {plain['wall']:.3f} s; "
          f"profiled total {total:.3f} s; the profiler inflates the Python parts) ---")
    rows = [
        ("Chain.residual (resfn)", res),
        ("Jacobian callback (assembly + scatter)", jac),
        ("  of which Chain.jacobian_blocks (assembly)", jac_blocks),
        ("  of which scatter into sksundae's matrix", jac - jac_blocks),
        ("IDA.step own time (SUNDIALS C + Cython glue + band copy)", step_own),
        ("output: emit (diagnostics + netCDF append)", emit),
        ("  of which Chain.diagnostics", diag),
        ("output: RunWriter create/attrs/close", writer),
        ("settle check (static_residual)", settle),
        ("_Solver setup (IDA creation)", solver_init),
        ("initial state (initial_positions, consistent_state)", start),
    ]
    for name, t in rows:
        print(f"  {name:<58} {t:8.3f} s  {100 * t / total:5.1f} %")
    other = total - res - jac - step_own - emit - writer - settle - solver_init - start
    print(f"  {'rest: driver loop in simulate(), IDAResult objects, ...':<58} {other:8.3f} s  {100 * other / total:5.1f} %")
    print()
    print("  top 15 by own time:")
    st.sort_stats("tottime").print_stats(15)


# ---------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", help=f"segment counts (default {list(DEFAULT_SIZES)})")
    ap.add_argument("--quick", action="store_true", help=f"sizes {list(QUICK_SIZES)}")
    ap.add_argument("--repeats", type=int, default=0, help="repeats per N (default 3 for N <= 400, 1 above)")
    ap.add_argument("--ivp-sizes", type=int, nargs="*", default=list(IVP_SIZES), help="N for the solve_ivp comparison")
    ap.add_argument("--ivp-cap", type=float, default=IVP_CAP, help="seconds before solve_ivp is stopped")
    ap.add_argument("--linsolver", choices=["auto", "band", "sparse"], default="auto",
                    help="run.linsolver of the IDA runs (default auto, the case default: band up to a 4 GiB template)")
    ap.add_argument("--kernels", nargs="+", choices=["numpy", "compiled"], default=["compiled"],
                    help="run.kernels of the settling runs; both (numpy compiled) also prints their ratio")
    ap.add_argument("--profile", type=int, metavar="N", help="only cProfile one settling run at this N")
    ap.add_argument("--profile-model", choices=list(MODELS), default="elastic")
    args = ap.parse_args(argv)
    global LINSOLVER, KERNELS
    LINSOLVER = args.linsolver
    KERNELS = args.kernels[-1]
    sizes = tuple(sorted(set(args.sizes))) if args.sizes else (QUICK_SIZES if args.quick else DEFAULT_SIZES)

    workdir = Path(tempfile.mkdtemp(prefix="bench_settle_"))
    t_start = time.perf_counter()
    try:
        if args.profile:
            profile(args.profile, args.profile_model, workdir)
            return 0
        header(args, sizes)
        kernel_choices = tuple(dict.fromkeys(args.kernels))
        by_kernels = measure_settling(sizes, args, workdir, kernel_choices)
        for kern, results in by_kernels.items():
            print(f"=== run.kernels = {kern} " + "=" * 76)
            for model in MODELS:
                table(model, sizes, results[model])
            ratio_table(sizes, results)
        if len(kernel_choices) == 2:
            kernels_ratio_table(sizes, by_kernels)
        if args.ivp_sizes:
            compare_ivp(args.ivp_sizes, args, workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    print(f"total benchmark time: {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
