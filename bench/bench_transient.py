#!/usr/bin/env python
"""Benchmark: work-precision of the release transient, catenaria against MoorDyn v2 (issue #19).

Not a test: it asserts nothing, it prints tables. Everything is measured in
one process, after warm-up runs, with medians over repeats.

The case is ``bench_moordyn.py``'s stiff line (l = 100 m, chord 80 m,
w = 500 N/m, EA = 5e7 N, in air), released at rest from the straight slack
start, 4 s of motion. Each tool is measured against its own converged
reference:

* catenaria (``run.method`` = "auto" and "ida", several ``run.rtol``,
  ``run.atol = min(1e-9, 1e-2 rtol)``) against IDA at rtol 1e-10,
  atol 1e-12 (N <= 200; above, the IMEX scheme at rtol 1e-8, atol 1e-10,
  checked against IDA where ``--check-ref`` asks and always at N = 100);
* MoorDyn (RK4 at dt = 1.3, 1.0, 0.7 and 0.35 dl/c, BA damping ratio 0.5 of the grid
  mode (ratio 1 makes RK4 at 0.7 dl/c unstable at N = 200: error 4e-2 l, measured), drag
  kd = 3 kg/m^2 in air as ``bench_moordyn.py``) against its
  own run at dt / 16 (N <= 200; dt / 4 above).

Accuracy measures: the position error, max over nodes and the outputs at
t = 0.5, 1.0, ..., 4.0 of |r - r_ref| / l; and the peak snap tension, the
largest end tension |T_b| sampled every 0.05 s (both tools sample at the
same times), as a relative error against the reference's peak. Both runs
sample every 0.05 s (catenaria: ``run.output_interval = 0.05``, its outputs
are exact, not interpolated; MoorDyn: steps in chunks of 0.05 s).

Printed: per N the table (tool, setting, median wall, error / l, error /
rtol, peak tension error, steps, what ran), then per N the cheapest setting
of each tool with error <= 1e-5 l and the ratio MoorDyn / catenaria at equal
accuracy (target >= 3 at N = 100, 200, 400).

Run::

    .venv/bin/python bench/bench_transient.py            # N = 100, 200, 400, 800 (long: references)
    .venv/bin/python bench/bench_transient.py --quick    # N = 100, 200
    .venv/bin/python bench/bench_transient.py --sizes 400 --repeats 1
    .venv/bin/python bench/bench_transient.py --quick --compression tension_only
    .venv/bin/python bench/bench_transient.py --quick --compression slack tension_only   # both laws, one process
    .venv/bin/python bench/bench_transient.py --quick --pairs 5   # + interleaved runs of the cheapest settings
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import catenaria as cat  # noqa: E402
from bench_moordyn import catenaria_case, header  # noqa: E402
from moordyn_driver import L, moordyn_dt, open_line  # noqa: E402

T_END = 4.0
SAMPLE = 0.05  # output / sampling interval of both tools
ERROR_EVERY = 10  # position error at every 10th sample: t = 0.5, 1.0, ...
ACCURACY = 1e-5  # equal accuracy: error / l at most this
ZETA, KD = 0.5, 3.0  # MoorDyn: drag of bench_moordyn's line, BA ratio 0.5 (1 is unstable at dt = 0.7 dl/c, N = 200)
#: the rtol grid is finer between 3e-4 and 3e-5 (2e-4, 5e-5 added): the cheapest setting meeting ACCURACY is picked
#: from it, and a decade between settings would hide up to 3x of work (N = 100: 1e-4 misses 1e-5 l by 37 %)
CAT_SETTINGS = {"auto": (3e-3, 1e-3, 3e-4, 2e-4, 1e-4, 5e-5, 3e-5, 1e-5, 1e-6), "ida": (1e-3, 1e-5, 1e-6, 1e-8)}
#: MoorDyn's steps, in dl/c: up to 1.3, where it still meets 1e-5 l at N = 100..400 (1.5e-6 .. 2.3e-6 l, measured;
#: RK4's limit on the undamped grid mode is sqrt(2) dl/c: 1.35 gives 2.6e-3 l at N = 400, 1.4 gives 5e-3 l at
#: N = 100). Until round 5 the grid stopped at 0.7, and every ratio printed was ~1.8x too kind to catenaria.
MD_FACTORS = (1.3, 1.0, 0.7, 0.35)


def atol_of(rtol: float) -> float:
    return min(1e-9, 1e-2 * rtol)


def run_catenaria(N: int, method: str, rtol: float, compression: str = "slack") -> dict:
    case = catenaria_case(N, "straight", compression=compression, t_end=T_END, output_interval=SAMPLE,
                          stop_when_settled=False, method=method, rtol=rtol, atol=atol_of(rtol))
    t0 = time.perf_counter()
    res = cat.simulate(case, None, progress=False)
    wall = time.perf_counter() - t0
    ds = res.dataset()
    xz = np.stack([ds.x.values, ds.z.values], axis=-1)[::ERROR_EVERY]
    tension = np.linalg.norm(np.column_stack([ds.force_b_x.values, ds.force_b_z.values]), axis=1)
    st = res.stats
    return dict(wall=wall, xz=xz, peak=float(np.max(tension)), steps=int(st["solver_steps"]),
                            rhs=int(st.get("solver_imex_force_calls", 0)),
                ran=st.get("solver_method_spans", "ida"), status=res.status)


def run_moordyn(N: int, factor: float, workdir: Path) -> dict:
    t0 = time.perf_counter()
    xz, tension = [], []
    with open_line(N, ZETA, KD, workdir, dt_factor=factor) as md:
        xz.append(md.positions_xz())
        for k in range(1, int(round(T_END / SAMPLE)) + 1):
            md.step(SAMPLE)
            tension.append(md.end_tension())
            if k % ERROR_EVERY == 0:
                xz.append(md.positions_xz())
        wall = time.perf_counter() - t0
    return dict(wall=wall, xz=np.array(xz), peak=float(np.max(tension)),
                steps=int(round(T_END / moordyn_dt(N, factor))), ran=f"RK4 dt = {factor:g} dl/c", status="complete")


def median_of(fn, repeats: int) -> dict:
    runs = [fn() for _ in range(repeats)]
    out = dict(runs[-1])
    out["wall"] = statistics.median(r["wall"] for r in runs)
    return out


def error(run: dict, ref: dict) -> float:
    return float(np.max(np.linalg.norm(run["xz"] - ref["xz"], axis=-1))) / L


def peak_error(run: dict, ref: dict) -> float:
    return abs(run["peak"] - ref["peak"]) / ref["peak"]


def cheapest(rows: list[dict]) -> dict | None:
    ok = [r for r in rows if r["err"] <= ACCURACY]
    return min(ok, key=lambda r: r["wall"]) if ok else None


def measure(N: int, args, workdir: Path) -> dict:
    rows = []
    for comp in args.compression:
        rows += measure_catenaria(N, args, comp)
    md_ref_factor = 0.7 / (16 if N <= 200 else 4)
    t0 = time.perf_counter()
    mref = run_moordyn(N, md_ref_factor, workdir)
    print(f"  reference MoorDyn: RK4 dt = {md_ref_factor:.4g} dl/c ({time.perf_counter() - t0:.1f} s)", flush=True)
    for f in MD_FACTORS:
        try:
            r = median_of(lambda: run_moordyn(N, f, workdir), args.repeats)
        except Exception as err:  # MoorDyn stops on NaN positions: that step is past its stability limit
            print(f"  MoorDyn   dt = {f:g} dl/c: failed ({err})", flush=True)
            continue
        r.update(tool="MoorDyn", setting=f"dt = {f:g} dl/c", rtol=math.nan, err=error(r, mref), perr=peak_error(r, mref))
        rows.append(r)
        print_row(r)
    return dict(rows=rows)


def measure_catenaria(N: int, args, comp: str) -> list[dict]:
    """catenaria's rows at one ``string.compression``, each law against its own reference."""
    print(f"  catenaria, string.compression = '{comp}'", flush=True)
    t0 = time.perf_counter()
    imex_ref = run_catenaria(N, "imex", 1e-8, comp) if N > 200 or N == 100 or args.check_ref else None
    if imex_ref is not None:
        print(f"  IMEX rtol 1e-8 ({time.perf_counter() - t0:.1f} s, {imex_ref['steps']} steps)", flush=True)
    if N <= 200 or args.check_ref:
        t0 = time.perf_counter()
        cref = run_catenaria(N, "ida", 1e-10, comp)
        print(f"  reference catenaria: IDA rtol 1e-10 atol 1e-12 ({time.perf_counter() - t0:.1f} s)", flush=True)
        if imex_ref is not None:
            print(f"  check: IMEX rtol 1e-8 against it: {error(imex_ref, cref):.2e} l, peak tension "
                  f"{peak_error(imex_ref, cref):.1e}", flush=True)
    else:
        cref = imex_ref
        print("  reference catenaria: IMEX rtol 1e-8 atol 1e-10", flush=True)
    rows = []
    for method, rtols in CAT_SETTINGS.items():
        if method == "ida" and N > args.ida_up_to:
            continue
        for rtol in rtols:
            r = median_of(lambda: run_catenaria(N, method, rtol, comp), args.repeats)
            r.update(tool="catenaria", setting=f"{method} rtol {rtol:g}", rtol=rtol, err=error(r, cref),
                     perr=peak_error(r, cref), comp=comp)
            rows.append(r)
            print_row(r)
    return rows


def print_row(r: dict) -> None:
    per_rtol = f"{r['err'] / r['rtol']:>8.2f}" if r["rtol"] == r["rtol"] else f"{'':>8}"
    work = f"{r['rhs']:>8}" if r.get("rhs") else f"{'':>8}"
    print(f"  {r['tool']:<9} {r['setting']:<20} {r['wall']:>8.3f} {r['err']:>9.2e} {per_rtol} {r['perr']:>9.1e} "
          f"{r['steps']:>8} {work}  {r['ran']}" + (f" ({r['comp']})" if "comp" in r else ""), flush=True)


def print_pairs(N: int, cat_row: dict, md_row: dict, pairs: int, workdir: Path) -> None:
    """``pairs`` runs of catenaria's and MoorDyn's cheapest settings, alternating; the median of the ratios."""
    method, _, rtol = cat_row["setting"].split()
    factor = float(md_row["setting"].split()[2])
    ratios = []
    for _ in range(pairs):
        wc = run_catenaria(N, method, float(rtol), cat_row["comp"])["wall"]
        wm = run_moordyn(N, factor, workdir)["wall"]
        ratios.append(wm / wc)
    print(f"{N:>5} | {cat_row['setting']} ({cat_row['comp']}) vs MoorDyn {md_row['setting']}: MoorDyn / catenaria median "
          f"{statistics.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f}, {pairs} pairs)", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 100, 200")
    ap.add_argument("--sizes", type=int, nargs="+", help="the N to measure")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per setting (median wall)")
    ap.add_argument("--compression", nargs="+", default=["slack"], choices=("slack", "tension_only"),
                    help="string.compression of catenaria's line, one or both (MoorDyn's law is its own either way)")
    ap.add_argument("--check-ref", action="store_true", help="check the reference against IDA at every N")
    ap.add_argument("--ida-up-to", type=int, default=400, help="largest N with the IDA rows (slow)")
    ap.add_argument("--pairs", type=int, default=0,
                    help="then this many interleaved runs of the two cheapest settings per N (median ratio)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ((100, 200) if args.quick else (100, 200, 400, 800))
    header(args, "bench_transient: work-precision of the release transient, catenaria vs MoorDyn v2 (RK4)", [
        f"released from the straight slack start, {T_END:g} s of motion; catenaria string.compression = "
        f"{', '.join(repr(c) for c in args.compression)}",
        f"samples every {SAMPLE:g} s; error = max over nodes and t = {SAMPLE * ERROR_EVERY:g}, "
        f"{2 * SAMPLE * ERROR_EVERY:g}, ... of |r - r_ref| / l",
        "peak err = relative error of the largest end tension sampled; each tool against its own reference"])
    start = time.perf_counter()
    cat.simulate(catenaria_case(50, "straight", t_end=1.0, stop_when_settled=False), None, progress=False)  # warm-up
    summary = {}
    with tempfile.TemporaryDirectory(prefix="bench_transient_") as tmp:
        for N in sizes:
            print(f"\n--- N = {N} ---", flush=True)
            res = measure(N, args, Path(tmp))
            print(f"  {'tool':<9} {'setting':<20} {'wall s':>8} {'error/l':>9} {'err/rtol':>8} {'peak err':>9} "
                  f"{'steps':>8} {'rhs':>8}  what ran")
            for r in res["rows"]:
                print_row(r)
            summary[N] = res["rows"]
    print(f"\n--- equal accuracy (error <= {ACCURACY:g} l): cheapest setting of each tool ---")
    print(f"{'N':>5} | {'catenaria':<22} {'wall s':>8} {'error/l':>9} {'compression':<12} | {'MoorDyn':<16} {'wall s':>8} {'error/l':>9} | "
          f"{'MoorDyn / catenaria':>19}")
    for (N, rows), comp in ((item, comp) for item in summary.items() for comp in args.compression):
        c = cheapest([r for r in rows if r["tool"] == "catenaria" and r["comp"] == comp])
        m = cheapest([r for r in rows if r["tool"] == "MoorDyn"])
        cs = f"{c['setting']:<22} {c['wall']:>8.3f} {c['err']:>9.2e}" if c else f"{'none':<22} {'':>8} {'':>9}"
        cs += f" {comp:<12}"
        ms = f"{m['setting']:<16} {m['wall']:>8.3f} {m['err']:>9.2e}" if m else f"{'none':<16} {'':>8} {'':>9}"
        ratio = f"{m['wall'] / c['wall']:>19.2f}" if c and m else f"{'n/a':>19}"
        print(f"{N:>5} | {cs} | {ms} | {ratio}")
    if args.pairs:
        print("\n--- interleaved pairs of the cheapest settings (back to back: a change of load hits both) ---")
        with tempfile.TemporaryDirectory(prefix="bench_transient_") as tmp:
            for (N, rows), comp in ((item, comp) for item in summary.items() for comp in args.compression):
                c = cheapest([r for r in rows if r["tool"] == "catenaria" and r["comp"] == comp])
                m = cheapest([r for r in rows if r["tool"] == "MoorDyn"])
                if c and m:
                    print_pairs(N, c, m, args.pairs, Path(tmp))
    print(f"\ntotal benchmark time: {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
