"""µs per problem of the exact engine against the other solvers, in one run (issue 9).

Usage::

    python benchmarks/bench_exact.py OUTPUT.md [--sizes 100,1000,10000,100000] [--repeats 3]
                                               [--threads 2] [--quick]

Workloads (kim2020; a pool of 500 gazes within ±30° (Fick yaw, pitch), each case drawing a
gaze and one of the six motions with a magnitude 0.5–2 × I α; the Hill bounds are those
of its gaze): ``l2``, ``l2-hill`` (l2 with Hill bounds), ``l1``, ``nnls`` and ``search``
(the 63-subset search without bounds). Contenders in the same run, on the same cases:

* ``exact``: :func:`eomopt.exact.solve_batch` (``fallback=None``) / :func:`eomopt.exact.search.search_batch`;
* ``cvxpy+clarabel``: ``ForceSolver(formulation, "clarabel")`` (DPP, built once) per case;
* ``qpsolvers:<name>``: ``qpsolvers.solve_qp`` per case on the problem scaled to unit size;
* ``daqp-api``: ``daqp.solve`` per case (the same scaled problem);
* ``proxsuite-batch``: ProxQP dense ``BatchQP`` + ``solve_in_parallel`` (solve time only; the
  Python loop that builds the batch is reported apart);
* ``scipy``: ``scipy.optimize.linprog`` (HiGHS) / ``lsq_linear`` per case;
* ``eomopt-search``: :func:`eomopt.analysis.search.search_subsets` per target.

Per-case contenders are timed on at most ``--cap`` cases of each size (the figure is µs per
problem measured on those; the Cap column says how many), everything else on all N. Each
time is the best of ``--repeats``; "ratio" is the contender's time over the exact engine's
at the same N. "max rel diff" is the largest |F − F_exact| / max |F_exact| over the cases
both solved (the objective for l1, whose forces need not be unique; the residual torque
‖ΔG F‖ / ‖T‖ for nnls, whose tie-broken minimiser is ill-conditioned). Peak memory is the
tracemalloc peak of the call (numpy allocations; numba's own work arrays are a few kB).
The compile time of the engine is measured in fresh subprocesses, with the on-disk cache
disabled (cold) and warm. Timings are reported, never asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
import tracemalloc
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import eomopt  # noqa: E402
from eomopt.exact import solve_batch, solve_one  # noqa: E402
from eomopt.exact.search import SUBSETS, search_batch  # noqa: E402
from eomopt.formulations.problem import ForceProblem, force_problem  # noqa: E402
from eomopt.mechanics.hill import hill_bounds  # noqa: E402
from eomopt.mechanics.paths import muscle_geometry  # noqa: E402

WORKLOADS = ("l2", "l2-hill", "l1", "nnls", "search")
#: Targets of issue 9 on 2 cores (µs per problem at N = 1e5).
TARGETS = {"l2": 0.3, "l2-hill": 2.0, "search": 5.0}


# --- cases ------------------------------------------------------------------------------------
def make_cases(n_max: int, seed: int = 0):
    """(G, T, lower, upper) arrays of n_max cases drawn from a pool of 500 gazes."""
    model = eomopt.load_problem("kim2020")
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-30, 30, (500, 2))
    Gs, lo, up = [], [], []
    for yaw, pitch in pool:
        geom = muscle_geometry(model, (yaw, pitch, 0.0))
        hb = hill_bounds(model, lengths=geom.lengths)
        Gs.append(geom.G)
        lo.append(hb.lower)
        up.append(hb.upper)
    Gs, lo, up = np.array(Gs), np.array(lo), np.array(up)
    motions = np.array([eomopt.motion_torque(model, m) for m in eomopt.MOTIONS])
    g = rng.integers(0, 500, n_max)
    T = motions[rng.integers(0, 6, n_max)] * rng.uniform(0.5, 2.0, (n_max, 1))
    return np.ascontiguousarray(Gs[g]), np.ascontiguousarray(T), np.ascontiguousarray(lo[g]), \
        np.ascontiguousarray(up[g]), pool[g]


def scaled_qp(G, T, lower, upper):
    """The problem scaled like eomopt's qpsolvers backend: Ĝ = G/g, T̂ = T/(g f), bounds / f."""
    g = np.abs(G).max()
    f = max(np.linalg.norm(T) / g, lower.max())
    ub = upper / f
    return G / g, T / (g * f), lower / f, np.where(np.isfinite(ub), ub, np.inf), f


# --- timing helpers --------------------------------------------------------------------------
def best_of(fn, repeats):
    """(best wall time s, result of the last call, tracemalloc peak bytes of one call)."""
    tracemalloc.start()
    out = fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out, peak


def rel_diff(F, ref, ok):
    """max |F − ref| / max |ref| over the rows where ok."""
    if not ok.any():
        return float("nan")
    d = np.abs(F[ok] - ref[ok]).max(axis=1) / np.maximum(np.abs(ref[ok]).max(axis=1), 1e-300)
    return float(d.max())


# --- contenders ------------------------------------------------------------------------------
def per_case(solve, G, T, lo, up):
    """Forces (n, 6) (NaN where the solver failed) of a per-case solver."""
    n = len(G)
    F = np.full((n, 6), np.nan)
    for c in range(n):
        try:
            x = solve(G[c], T[c], lo[c], up[c])
        except Exception:  # a solver failure is a row, not a crash of the benchmark
            x = None
        if x is not None and np.all(np.isfinite(x)):
            F[c] = x
    return F


def qp_terms(workload, Gh, Th):
    if workload == "nnls":
        from eomopt.exact.scaling import NNLS_TIE_BREAK

        return 2.0 * (Gh.T @ Gh + NNLS_TIE_BREAK * np.eye(6)), -2.0 * Gh.T @ Th
    if workload == "l1":
        return np.zeros((6, 6)), np.ones(6)
    return 2.0 * np.eye(6), np.zeros(6)


def qpsolvers_solver(name, workload, hill):
    import qpsolvers

    def solve(G, T, lo, up):
        Gh, Th, lb, ub, f = scaled_qp(G, T, lo if hill else np.zeros(6), up if hill else np.full(6, np.inf))
        P, q = qp_terms(workload, Gh, Th)
        eq = workload != "nnls"
        opts = {"daqp": {}, "piqp": {"eps_abs": 1e-12, "eps_rel": 1e-12}, "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0},
                "highs": {}}.get(name, {})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(P, q, A=Gh if eq else None, b=Th if eq else None, lb=lb,
                                   ub=ub if np.isfinite(ub).any() else None, solver=name, **opts)
        return None if x is None else x * f
    return solve


def daqp_api(workload, hill):
    import daqp

    def solve(G, T, lo, up):
        Gh, Th, lb, ub, f = scaled_qp(G, T, lo if hill else np.zeros(6), up if hill else np.full(6, np.inf))
        P, q = qp_terms(workload, Gh, Th)
        big = 1e30
        if workload == "nnls":
            A = np.zeros((0, 6))
            bu, bl, sense = np.minimum(ub, big), lb, np.zeros(6, dtype=np.int32)
        else:
            A = Gh
            bu = np.concatenate([np.minimum(ub, big), Th])
            bl = np.concatenate([lb, Th])
            sense = np.concatenate([np.zeros(6, dtype=np.int32), np.full(3, 5, dtype=np.int32)])
        kw = {"eps_prox": 1e-6} if workload == "l1" else {}
        x, fval, flag, info = daqp.solve(P, q, A, bu, bl, sense, **kw)
        return x * f if flag == 1 else None
    return solve


def proxsuite_batch(G, T, lo, up, workload, hill, threads):
    """(setup s, solve s, forces) of ProxQP's solve_in_parallel on the whole batch."""
    from proxsuite import proxqp

    n = len(G)
    t0 = time.perf_counter()
    batch = proxqp.dense.BatchQP()
    fs = np.empty(n)
    C = np.eye(6)
    for c in range(n):
        Gh, Th, lb, ub, f = scaled_qp(G[c], T[c], lo[c] if hill else np.zeros(6), up[c] if hill else np.full(6, np.inf))
        P, q = qp_terms(workload, Gh, Th)
        fs[c] = f
        qp = batch.init_qp_in_place(6, 3, 6)
        qp.settings.eps_abs = 1e-9
        qp.settings.eps_rel = 0.0
        qp.settings.verbose = False
        qp.init(P, q, Gh, Th, C, lb, np.minimum(ub, 1e20))
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    proxqp.dense.solve_in_parallel(qps=batch, num_threads=threads)
    solve = time.perf_counter() - t1
    F = np.array([batch.get(c).results.x for c in range(n)]) * fs[:, None]
    return setup, solve, F


def force_solver(workload, hill):
    from eomopt.solvers.engine import ForceSolver

    name = {"l2-hill": "l2"}.get(workload, workload)
    fs = ForceSolver(name, "clarabel")

    def solve(G, T, lo, up):
        kw = dict(lower=lo, upper=up) if hill else {}
        sol = fs.solve(ForceProblem(G=G, torque=T, **kw))
        return sol.forces if sol.ok else None
    return solve


def scipy_solver(workload):
    from scipy.optimize import linprog, lsq_linear

    def solve(G, T, lo, up):
        Gh, Th, lb, ub, f = scaled_qp(G, T, np.zeros(6), np.full(6, np.inf))
        if workload == "l1":
            r = linprog(np.ones(6), A_eq=Gh, b_eq=Th, bounds=[(0, None)] * 6, method="highs")
            return r.x * f if r.status == 0 else None
        from eomopt.exact.scaling import NNLS_TIE_BREAK

        A = np.vstack([Gh, np.sqrt(NNLS_TIE_BREAK) * np.eye(6)])
        r = lsq_linear(A, np.concatenate([Th, np.zeros(6)]), bounds=(0, np.inf), method="bvls")
        return r.x * f
    return solve


# --- one workload ----------------------------------------------------------------------------
def run_workload(workload, cases, sizes, repeats, threads, cap, quick):
    G, T, lo, up, gaze = cases
    hill = workload == "l2-hill"
    form = "l2" if hill else workload
    rows = []
    for n in sizes:
        g, t, lw, u = G[:n], T[:n], lo[:n], up[:n]
        if workload == "search":
            dt, res, peak = best_of(lambda: search_batch(g, t, threads=threads), repeats)
            rows.append(dict(contender="exact", n=n, cap=n, us=dt / n * 1e6, peak=peak, diff=0.0, ok=1.0))
            m = min(n, 5 if quick else 20)
            model = eomopt.load_problem("kim2020")
            from eomopt.analysis.search import search_subsets

            t0 = time.perf_counter()
            agree = 0
            for c in range(m):
                p = force_problem(model, torque=t[c], orientation=(gaze[c, 0], gaze[c, 1], 0.0))
                ref = search_subsets(model, torque=p.torque, orientation=p.orientation)
                agree += all(ref.get(s).balanced == res.balanced[c, k] for k, s in enumerate(SUBSETS))
            el = time.perf_counter() - t0
            rows.append(dict(contender="eomopt-search", n=n, cap=m, us=el / m * 1e6, peak=float("nan"),
                             diff=float("nan"), ok=agree / m, note="ok = same balanced sets"))
            continue
        kw = dict(lower=lw, upper=u) if hill else {}
        dt, res, peak = best_of(lambda: solve_batch(g, t, formulation=form, fallback=None, threads=threads, **kw),
                                repeats)
        ref = res.forces
        ok_ref = res.status == "optimal"
        rows.append(dict(contender="exact", n=n, cap=n, us=dt / n * 1e6, peak=peak, diff=0.0, ok=ok_ref.mean()))
        contenders = [("cvxpy+clarabel", force_solver(workload, hill), 50 if quick else 300)]
        if workload in ("l2", "l2-hill", "nnls"):
            for name in ("daqp", "piqp", "proxqp"):
                contenders.append((f"qpsolvers:{name}", qpsolvers_solver(name, workload, hill), cap))
            contenders.append(("daqp-api", daqp_api(workload, hill), None))
        if workload == "l1":
            contenders.append(("qpsolvers:highs", qpsolvers_solver("highs", workload, hill), cap))
            contenders.append(("daqp-api", daqp_api(workload, hill), cap))
        if workload in ("l1", "nnls"):
            contenders.append(("scipy", scipy_solver(workload), cap))
        for name, solve, ncap in contenders:
            m = n if ncap is None else min(n, ncap)
            dt_c, F, _ = best_of(lambda: per_case(solve, g[:m], t[:m], lw[:m], u[:m]), 1 if m > 2000 else repeats)
            good = np.all(np.isfinite(F), axis=1)
            both = good & ok_ref[:m]
            if workload == "l1":
                obj = F.sum(axis=1)
                ref_obj = res.objective[:m]
                diff = float(np.max(np.abs(obj[both] - ref_obj[both]) / ref_obj[both])) if both.any() else float("nan")
            elif workload == "nnls":
                # the nnls minimiser is ill-conditioned (tie-break 1e-9); compare the residual torque
                r = np.einsum("nij,nj->ni", g[:m], np.where(both[:, None], F, 0.0)) - t[:m]
                d = np.linalg.norm(r - res.residual[:m], axis=1) / np.linalg.norm(t[:m], axis=1)
                diff = float(d[both].max()) if both.any() else float("nan")
            else:
                diff = rel_diff(F, ref[:m], good & ok_ref[:m])
            rows.append(dict(contender=name, n=n, cap=m, us=dt_c / m * 1e6, peak=float("nan"), diff=diff,
                             ok=good.mean()))
        if workload in ("l2", "l2-hill", "nnls"):
            m = n if not quick else min(n, 2000)
            try:
                setup, solve_t, F = proxsuite_batch(g[:m], t[:m], lw[:m], u[:m], workload, hill, threads)
                good = np.all(np.isfinite(F), axis=1)
                if workload == "nnls":
                    r = np.einsum("nij,nj->ni", g[:m], np.where(good[:, None], F, 0.0)) - t[:m]
                    d = np.linalg.norm(r - res.residual[:m], axis=1) / np.linalg.norm(t[:m], axis=1)
                    diff = float(d[good & ok_ref[:m]].max()) if (good & ok_ref[:m]).any() else float("nan")
                else:
                    diff = rel_diff(F, ref[:m], good & ok_ref[:m])
                rows.append(dict(contender="proxsuite-batch", n=n, cap=m, us=solve_t / m * 1e6, peak=float("nan"),
                                 diff=diff, ok=good.mean(),
                                 note=f"+ {setup / m * 1e6:.1f} µs/problem to build the batch in Python"))
            except Exception as exc:  # noqa: BLE001 - a failing contender is a row
                rows.append(dict(contender="proxsuite-batch", n=n, cap=m, us=float("nan"), peak=float("nan"),
                                 diff=float("nan"), ok=0.0, note=f"failed: {type(exc).__name__}: {exc}"[:120]))
    exact_us = {r["n"]: r["us"] for r in rows if r["contender"] == "exact"}
    for r in rows:
        r["ratio"] = r["us"] / exact_us[r["n"]] if np.isfinite(r["us"]) else float("nan")
    return rows


# --- compile time, solve_one -----------------------------------------------------------------
_COMPILE_SNIPPET = """
import time, numpy as np
t0 = time.perf_counter()
import eomopt
from eomopt.exact import solve_batch
from eomopt.exact.search import search_batch
t1 = time.perf_counter()
m = eomopt.load_problem("kim2020")
G = eomopt.moment_matrix(m)[None]; T = eomopt.motion_torque(m, "adduction")[None]
t = time.perf_counter(); solve_batch(G, T, fallback=None); t2 = time.perf_counter() - t
t = time.perf_counter(); search_batch(G, T); t3 = time.perf_counter() - t
print(f"{t1 - t0:.3f} {t2:.3f} {t3:.3f}")
"""


def compile_times():
    """{'cold': (import, first solve, first search), 'warm': (...)} in s, in fresh processes."""
    out = {}
    for label, env in (("cold (EOMOPT_NUMBA_CACHE=0)", {"EOMOPT_NUMBA_CACHE": "0"}), ("warm (cached)", {})):
        r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], capture_output=True, text=True,
                           env={**os.environ, **env}, cwd=str(ROOT), timeout=1800)
        out[label] = tuple(float(v) for v in r.stdout.split()) if r.returncode == 0 else (float("nan"),) * 3
    # a warm run requires the cache to have been written by an earlier cached run
    r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], capture_output=True, text=True, cwd=str(ROOT),
                       timeout=1800)
    if r.returncode == 0:
        out["warm (cached)"] = tuple(float(v) for v in r.stdout.split())
    return out


def solve_one_overhead(cases, repeats):
    G, T = cases[0], cases[1]
    solve_one(G[0], T[0], fallback=None)
    best = float("inf")
    m = min(200, len(G))
    for _ in range(repeats):
        t = time.perf_counter()
        for c in range(m):
            solve_one(G[c], T[c], fallback=None)
        best = min(best, (time.perf_counter() - t) / m)
    return best * 1e6


# --- report --------------------------------------------------------------------------------
def fmt(v, spec=".3g"):
    return "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def report(path, results, compile_t, one_us, args):
    import importlib.metadata as md

    def ver(p):
        try:
            return md.version(p)
        except md.PackageNotFoundError:
            return "?"
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=str(ROOT))
    lines = ["# Exact engine benchmark (issue 9)", "",
             f"Generated {datetime.now(timezone.utc).isoformat(timespec='seconds')} by `benchmarks/bench_exact.py`"
             f" at commit {commit.stdout.strip() or '?'} on {platform.platform()}, {platform.processor() or '?'}, "
             f"{os.cpu_count()} CPUs, Python {platform.python_version()}; numpy {ver('numpy')}, numba {ver('numba')}, "
             f"clarabel {ver('clarabel')}, cvxpy {ver('cvxpy')}, qpsolvers {ver('qpsolvers')}, daqp {ver('daqp')}, "
             f"piqp {ver('piqp')}, proxsuite {ver('proxsuite')}, scipy {ver('scipy')}.", "",
             f"Sizes {args.sizes}, best of {args.repeats}, {args.threads} threads for the exact engine and ProxSuite"
             f"{' (quick run)' if args.quick else ''}. µs = wall time per problem; ratio = µs / exact's µs at the same N.",
             ""]
    lines += ["## Compile time of the engine (fresh processes)", "", "| run | import (s) | first solve_batch (s) | "
              "first search_batch (s) |", "|---|---|---|---|"]
    for label, (a, b, c) in compile_t.items():
        lines.append(f"| {label} | {fmt(a, '.2f')} | {fmt(b, '.2f')} | {fmt(c, '.2f')} |")
    lines += ["", f"`solve_one` (N = 1, fallback off): {one_us:.1f} µs per call.", ""]
    for workload, rows in results.items():
        lines += [f"## {workload}", "", "| contender | N | cases timed | µs / problem | ratio | max rel diff | solved | "
                  "peak MB | note |", "|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(rows, key=lambda r: (r["n"], r["contender"] != "exact", r["us"])):
            lines.append(f"| {r['contender']} | {r['n']} | {r['cap']} | {fmt(r['us'])} | {fmt(r['ratio'])} | "
                         f"{fmt(r['diff'], '.1e')} | {r['ok']:.1%} | {fmt(r['peak'] / 1e6 if np.isfinite(r['peak']) else None)} "
                         f"| {r.get('note', '')} |")
        if workload in TARGETS:
            big = max(r["n"] for r in rows)
            ex = next(r["us"] for r in rows if r["contender"] == "exact" and r["n"] == big)
            lines.append("")
            lines.append(f"Target: ≤ {TARGETS[workload]} µs per problem at N = 1e5; measured {ex:.3g} µs at N = {big}.")
            if workload == "l2":
                for name, k in (("proxsuite-batch", 100), ("daqp-api", 20)):
                    other = [r["us"] for r in rows if r["contender"] == name and r["n"] == big]
                    if other:
                        lines.append(f"Ratio {name} / exact at N = {big}: {other[0] / ex:.0f}× (target ≥ {k}×).")
        lines.append("")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", help="Markdown file to write")
    parser.add_argument("--sizes", default="100,1000,10000,100000")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--cap", type=int, default=2000, help="cases timed for per-case contenders")
    parser.add_argument("--workloads", default=",".join(WORKLOADS))
    parser.add_argument("--quick", action="store_true", help="small caps, to check the script works")
    args = parser.parse_args(argv)
    import logging

    logging.disable(logging.WARNING)
    sizes = [int(s) for s in args.sizes.split(",")]
    cap = min(args.cap, 200) if args.quick else args.cap
    cases = make_cases(max(sizes))
    solve_batch(cases[0][:2], cases[1][:2], fallback=None)  # compile / load the kernels before timing
    search_batch(cases[0][:2], cases[1][:2])
    results = {}
    for workload in args.workloads.split(","):
        print(f"{workload} …", file=sys.stderr, flush=True)
        results[workload] = run_workload(workload, cases, sizes, args.repeats, args.threads, cap, args.quick)
    print("compile times …", file=sys.stderr, flush=True)
    compile_t = compile_times()
    one_us = solve_one_overhead(cases, args.repeats)
    report(args.output, results, compile_t, one_us, args)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
