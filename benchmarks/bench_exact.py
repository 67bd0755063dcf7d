"""µs per problem of the exact engine against the other solvers, in one run (issues 9 and 18).

Usage::

    python benchmarks/bench_exact.py OUTPUT.md [--sizes 100,1000,10000,100000] [--repeats 3]
                                               [--threads 2] [--cap 2000] [--budget 10]
                                               [--workloads l2,l2-hill,l1,nnls,search] [--quick]

Workloads (kim2020; a pool of 500 gazes within ±30° (Fick yaw, pitch), each case drawing a
gaze and one of the six motions with a magnitude 0.5–2 × I α; the Hill bounds are those
of its gaze): ``l2``, ``l2-hill`` (l2 with Hill bounds), ``l1``, ``nnls`` and ``search``
(the 63-subset search without bounds). Contenders in the same run, on the same cases:

* ``exact``: :func:`eomopt.exact.solve_batch` (``fallback=None``) / :func:`eomopt.exact.search.search_batch`;
* ``cvxpy+clarabel``: ``ForceSolver(formulation, "clarabel")`` (DPP, built once) per case;
* ``qpsolvers:<name>``: ``qpsolvers.solve_qp`` per case on the problem scaled to unit size;
* ``daqp-api``: ``daqp.solve`` per case (the same scaled problem, its bounds stacked for DAQP);
* ``proxsuite-batch``: ProxQP dense ``BatchQP`` + ``solve_in_parallel`` (solve time only; the
  Python loop that builds the batch is reported apart);
* ``scipy``: ``scipy.optimize.linprog`` (HiGHS) / ``lsq_linear`` per case;
* ``eomopt-search``: :func:`eomopt.analysis.search.search_subsets` per target on the LP path
  (``engine="lp"``: a HiGHS balance LP and DAQP solves per subset), eomopt's search before the engine.

Per-case contenders are timed on at most ``--cap`` cases of each size (the figure is µs per
problem measured on those; the "cases timed" column says how many), and on fewer, with
fewer repeats, where one pass would exceed about ``--budget`` seconds (estimated from a
10-case probe; ProxSuite's batch likewise from a 200-case probe); the exact engine always
runs on all N. A per-case contender's input (scaling, P, q, stacked bounds; the
ForceProblem for cvxpy) is built before the clock starts, so its time is that of the
solver call alone (for ``cvxpy+clarabel``: ``ForceSolver.solve``, eomopt's checks included);
the exact engine's time is its whole call, validation and scaling included. Each
time is the best of ``--repeats`` (the "best of" column); "ratio" is the contender's time over the exact engine's
at the same N. "max rel diff" is the largest |F − F_exact| / max |F_exact| over the cases
both solved (the objective for l1, whose forces need not be unique; the residual torque
‖ΔG F‖ / ‖T‖ for nnls, whose tie-broken minimiser is ill-conditioned). Peak memory is the
tracemalloc peak of the call (numpy allocations; numba's own work arrays are a few kB).
The cold start is measured in fresh subprocesses against an empty ``NUMBA_CACHE_DIR`` (what
a fresh install sees): the first case and the first target (answered by the interpreted
kernels, issue 18), then a batch beyond the interpreted budget (the entry points' compile);
and the same warm. The report opens with the verdict on each target of issues 9 and 18 and
records the load average before and after; targets are judged only when it stayed at most
1.5 (:mod:`machine`), since the machine may be shared. The engine is timed compiled
(:func:`eomopt.exact.jit.compiled_only`). ``--quick`` (a check that the
script works) caps per-case contenders at 200 cases and 1 s and skips the cold compile
(minutes). Timings are reported, never asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
import warnings
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import eomopt  # noqa: E402
from eomopt.exact import solve_batch, solve_one  # noqa: E402
from eomopt.exact.search import SUBSETS, search_batch  # noqa: E402
from eomopt.formulations.problem import ForceProblem, force_problem  # noqa: E402
from eomopt.mechanics.hill import hill_bounds  # noqa: E402
from eomopt.mechanics.paths import muscle_geometry  # noqa: E402
from machine import LOAD_LIMIT, LoadRecord  # noqa: E402

WORKLOADS = ("l2", "l2-hill", "l1", "nnls", "search")
#: Targets of issue 9 on 2 cores (µs per problem at N = 1e5).
TARGETS = {"l2": 0.3, "l2-hill": 2.0, "search": 5.0}
#: Issue 18: the first solve and the first search of a fresh install, in s each.
COLD_TARGET = 10.0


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
def best_of(fn, repeats, trace=True):
    """(best wall time s, result of the last call, tracemalloc peak bytes of one call or NaN).

    The traced call (when ``trace``) is not timed: tracemalloc slows allocation-heavy code.
    """
    peak = float("nan")
    out = None
    if trace:
        tracemalloc.start()
        out = fn()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    best = float("inf")
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out, peak


def plan(t_case, m_max, repeats, budget, floor=10):
    """(cases, repeats) so that one contender at one N takes about ``budget`` s at most.

    ``t_case`` is the s per case of a probe; at least ``floor`` cases (or all of m_max) and
    one pass are timed whatever the budget.
    """
    if not np.isfinite(t_case) or t_case <= 0:
        return m_max, repeats
    m = int(min(m_max, max(min(floor, m_max), budget // t_case)))
    r = int(min(repeats, max(1, budget // (m * t_case))))
    return m, r


def rel_diff(F, ref, ok):
    """max |F − ref| / max |ref| over the rows where ok."""
    if not ok.any():
        return float("nan")
    d = np.abs(F[ok] - ref[ok]).max(axis=1) / np.maximum(np.abs(ref[ok]).max(axis=1), 1e-300)
    return float(d.max())


# --- contenders ------------------------------------------------------------------------------
# A per-case contender is (prepare, call): prepare(G, T, lower, upper) builds the solver's own
# input for one case (scaling, P, q, stacked bounds) outside the timed loop, so that the time is
# that of the solver's call alone; call(*prepared) returns the forces in N or None.
def per_case(contender, inputs):
    """Forces (n, 6) (NaN where the solver failed) of a per-case solver on prepared inputs."""
    _, call = contender
    F = np.full((len(inputs), 6), np.nan)
    for c, args in enumerate(inputs):
        try:
            x = call(*args)
        except Exception:  # noqa: BLE001 - a solver failure is a row, not a crash of the benchmark
            x = None
        if x is not None and np.all(np.isfinite(x)):
            F[c] = x
    return F


def prepare_all(contender, G, T, lo, up):
    prepare, _ = contender
    return [prepare(G[c], T[c], lo[c], up[c]) for c in range(len(G))]


def qp_terms(workload, Gh, Th):
    if workload == "nnls":
        NNLS_TIE_BREAK = eomopt.get_formulation("nnls").tie_break

        return 2.0 * (Gh.T @ Gh + NNLS_TIE_BREAK * np.eye(6)), -2.0 * Gh.T @ Th
    if workload == "l1":
        return np.zeros((6, 6)), np.ones(6)
    return 2.0 * np.eye(6), np.zeros(6)


def _scaled(G, T, lo, up, hill):
    return scaled_qp(G, T, lo if hill else np.zeros(6), up if hill else np.full(6, np.inf))


def qpsolvers_solver(name, workload, hill):
    import qpsolvers

    opts = {"daqp": {}, "piqp": {"eps_abs": 1e-12, "eps_rel": 1e-12}, "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0},
            "highs": {}}.get(name, {})
    eq = workload != "nnls"

    def prepare(G, T, lo, up):
        Gh, Th, lb, ub, f = _scaled(G, T, lo, up, hill)
        P, q = qp_terms(workload, Gh, Th)
        return P, q, Gh if eq else None, Th if eq else None, lb, ub if np.isfinite(ub).any() else None, f

    def call(P, q, A, b, lb, ub, f):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(P, q, A=A, b=b, lb=lb, ub=ub, solver=name, **opts)
        return None if x is None else x * f
    return prepare, call


def daqp_api(workload, hill):
    import daqp

    kw = {"eps_prox": 1e-6} if workload == "l1" else {}

    def prepare(G, T, lo, up):
        Gh, Th, lb, ub, f = _scaled(G, T, lo, up, hill)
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
        return P, q, np.ascontiguousarray(A), bu, bl, sense, f

    def call(P, q, A, bu, bl, sense, f):
        x, fval, flag, info = daqp.solve(P, q, A, bu, bl, sense, **kw)
        return x * f if flag == 1 else None
    return prepare, call


def proxsuite_batch(G, T, lo, up, workload, hill, threads):
    """(setup s, solve s, forces) of ProxQP's solve_in_parallel on the whole batch."""
    from proxsuite import proxqp

    n = len(G)
    t0 = time.perf_counter()
    batch = proxqp.dense.BatchQP()
    fs = np.empty(n)
    C = np.eye(6)
    for c in range(n):
        Gh, Th, lb, ub, f = _scaled(G[c], T[c], lo[c], up[c], hill)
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

    def prepare(G, T, lo, up):
        return (ForceProblem(G=G, torque=T, **(dict(lower=lo, upper=up) if hill else {})),)

    def call(problem):
        sol = fs.solve(problem)
        return sol.forces if sol.ok else None
    return prepare, call


def scipy_solver(workload):
    from scipy.optimize import linprog, lsq_linear

    NNLS_TIE_BREAK = eomopt.get_formulation("nnls").tie_break

    def prepare(G, T, lo, up):
        Gh, Th, lb, ub, f = scaled_qp(G, T, np.zeros(6), np.full(6, np.inf))
        if workload == "l1":
            return Gh, Th, f
        return np.vstack([Gh, np.sqrt(NNLS_TIE_BREAK) * np.eye(6)]), np.concatenate([Th, np.zeros(6)]), f

    def call(A, b, f):
        if workload == "l1":
            r = linprog(np.ones(6), A_eq=A, b_eq=b, bounds=[(0, None)] * 6, method="highs")
            return r.x * f if r.status == 0 else None
        return lsq_linear(A, b, bounds=(0, np.inf), method="bvls").x * f
    return prepare, call


def compare(workload, F, res, g, t, m):
    """(max rel diff against the exact engine, solved fraction) of a contender's forces on the first m cases."""
    good = np.all(np.isfinite(F), axis=1)
    both = good & (res.status[:m] == "optimal")
    if not both.any():
        return float("nan"), float(good.mean())
    if workload == "l1":  # the l1 forces need not be unique: compare the objective
        obj = F.sum(axis=1)
        ref_obj = res.objective[:m]
        return float(np.max(np.abs(obj[both] - ref_obj[both]) / ref_obj[both])), float(good.mean())
    if workload == "nnls":  # the minimiser is ill-conditioned (tie-break 1e-9): compare the residual torque
        r = np.einsum("nij,nj->ni", g[:m], np.where(good[:, None], F, 0.0)) - t[:m]
        d = np.linalg.norm(r - res.residual[:m], axis=1) / np.linalg.norm(t[:m], axis=1)
        return float(d[both].max()), float(good.mean())
    return rel_diff(F, res.forces[:m], both), float(good.mean())


# --- one workload ----------------------------------------------------------------------------
def run_workload(workload, cases, sizes, repeats, threads, cap, quick, budget):
    G, T, lo, up, gaze = cases
    hill = workload == "l2-hill"
    form = "l2" if hill else workload
    rows = []
    for n in sizes:
        g, t, lw, u = G[:n], T[:n], lo[:n], up[:n]
        if workload == "search":
            dt, res, peak = best_of(lambda: search_batch(g, t, threads=threads), repeats)
            rows.append(dict(contender="exact", n=n, cap=n, us=dt / n * 1e6, peak=peak, diff=0.0, ok=1.0,
                             reps=repeats))
            m = min(n, 5 if quick else 20)
            model = eomopt.load_problem("kim2020")
            from eomopt.analysis.search import search_subsets

            problems = [force_problem(model, torque=t[c], orientation=(gaze[c, 0], gaze[c, 1], 0.0))
                        for c in range(m)]
            t0 = time.perf_counter()
            refs = [search_subsets(model, torque=p.torque, orientation=p.orientation, engine="lp") for p in problems]
            el = time.perf_counter() - t0
            agree = sum(all(ref.get(s).balanced == res.balanced[c, k] for k, s in enumerate(SUBSETS))
                        for c, ref in enumerate(refs))
            rows.append(dict(contender="eomopt-search", n=n, cap=m, us=el / m * 1e6, peak=float("nan"),
                             diff=float("nan"), ok=agree / m, reps=1,
                             note="ok = same balanced sets; search_subsets builds its G per target"))
            continue
        kw = dict(lower=lw, upper=u) if hill else {}
        dt, res, peak = best_of(lambda: solve_batch(g, t, formulation=eomopt.get_formulation(form), threads=threads, **kw),
                                repeats)
        rows.append(dict(contender="exact", n=n, cap=n, us=dt / n * 1e6, peak=peak, diff=0.0,
                         ok=float((res.status == "optimal").mean()), reps=repeats,
                         note=f"certified {res.certified.mean():.1%}"))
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
        for name, solver, ncap in contenders:
            m_max = n if ncap is None else min(n, ncap)
            probe_n = min(m_max, 10)
            probe = prepare_all(solver, g[:probe_n], t[:probe_n], lw[:probe_n], u[:probe_n])
            per_case(solver, probe[:1])  # warm-up (first-call set-up of the solver)
            t0 = time.perf_counter()
            per_case(solver, probe)
            m, reps = plan((time.perf_counter() - t0) / probe_n, m_max, repeats, budget)
            inputs = prepare_all(solver, g[:m], t[:m], lw[:m], u[:m])
            dt_c, F, _ = best_of(lambda: per_case(solver, inputs), reps, trace=False)
            diff, ok = compare(workload, F, res, g, t, m)
            rows.append(dict(contender=name, n=n, cap=m, us=dt_c / m * 1e6, peak=float("nan"), diff=diff, ok=ok,
                             reps=reps))
        if workload in ("l2", "l2-hill", "nnls"):
            m_max = n if not quick else min(n, 2000)
            try:
                probe_n = min(m_max, 200)
                setup, solve_t, _ = proxsuite_batch(g[:probe_n], t[:probe_n], lw[:probe_n], u[:probe_n], workload,
                                                    hill, threads)
                m, _ = plan((setup + solve_t) / probe_n, m_max, 1, budget, floor=probe_n)
                setup, solve_t, F = proxsuite_batch(g[:m], t[:m], lw[:m], u[:m], workload, hill, threads)
                diff, ok = compare(workload, F, res, g, t, m)
                rows.append(dict(contender="proxsuite-batch", n=n, cap=m, us=solve_t / m * 1e6, peak=float("nan"),
                                 diff=diff, ok=ok, reps=1,
                                 note=f"+ {setup / m * 1e6:.1f} µs/problem to build the batch in Python"))
            except Exception as exc:  # noqa: BLE001 - a failing contender is a row
                rows.append(dict(contender="proxsuite-batch", n=n, cap=m_max, us=float("nan"), peak=float("nan"),
                                 diff=float("nan"), ok=0.0, reps=1,
                                 note=f"failed: {type(exc).__name__}: {exc}"[:120]))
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
from eomopt.exact.drivers import INTERPRET_CASES
from eomopt.exact.search import INTERPRET_TARGETS, search_batch
t1 = time.perf_counter()
m = eomopt.load_problem("kim2020")
G = eomopt.moment_matrix(m)[None]; T = eomopt.motion_torque(m, "adduction")[None]
t = time.perf_counter(); solve_batch(G, T, fallback=None); t2 = time.perf_counter() - t
t = time.perf_counter(); search_batch(G, T); t3 = time.perf_counter() - t
# batches beyond what is answered interpreted: these compile (or load) the entry points
n, k = INTERPRET_CASES + 1, INTERPRET_TARGETS + 1
t = time.perf_counter(); solve_batch(np.repeat(G, n, 0), np.repeat(T, n, 0), fallback=None, threads=1)
t4 = time.perf_counter() - t
t = time.perf_counter(); search_batch(np.repeat(G, k, 0), np.repeat(T, k, 0), threads=1); t5 = time.perf_counter() - t
print(f"{t1 - t0:.3f} {t2:.3f} {t3:.3f} {t4:.3f} {t5:.3f}")
"""
#: Columns of the compile-time table (the figures the snippet prints, in order).
COMPILE_COLUMNS = ("import (s)", "first solve_batch, 1 case (s)", "first search_batch, 1 target (s)",
                   "solve_batch beyond the interpreted budget: compile (s)",
                   "search_batch beyond the interpreted budget: compile (s)")


def compile_times(cold=True):
    """{label: (import, first solve, first search, solve compile, search compile)} in s, each in a fresh process.

    Cold: an empty NUMBA_CACHE_DIR (as after a fresh install): the first single case and the
    first single target are answered by the interpreted kernels (eomopt.exact.jit.runner), the
    batches after them compile the two entry points. Warm: the cache written by this process's
    own first calls (main() makes them), loaded. A failed run is a row of NaN with its error.
    """
    fresh = tempfile.mkdtemp(prefix="eomopt-numba-")  # an empty cache directory: what a fresh install sees
    runs = ([("cold (empty NUMBA_CACHE_DIR)", {"NUMBA_CACHE_DIR": fresh})] if cold else []) + \
        [("warm (cached)", {"EOMOPT_NUMBA_CACHE": "1"})]
    out = {}
    k = len(COMPILE_COLUMNS)
    for label, env in runs:
        r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], capture_output=True, text=True,
                           env={**os.environ, **env}, cwd=str(ROOT), timeout=1800)
        try:
            out[label] = tuple(float(v) for v in r.stdout.split()[-k:]) if r.returncode == 0 else None
        except ValueError:
            out[label] = None
        if out[label] is None or len(out[label]) != k:
            out[label] = (float("nan"),) * k
            print(f"compile-time run {label} failed: {r.stderr.strip()[-300:]}", file=sys.stderr)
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


def _exact_row(rows, n):
    return next((r for r in rows if r["contender"] == "exact" and r["n"] == n), None)


def target_lines(results, load, compile_t=None, n_target=100_000):
    """The verdict on each target of issues 9 and 18, with the measured figure (Markdown lines).

    A target is judged only at N = n_target and when the machine was quiet (machine.LoadRecord).
    """
    def verdict(ok, judged=True):
        return load.verdict(ok) if judged else f"not judged (N < {n_target})"

    lines = ["## Targets", "",
             f"Measured in this run, at N = {n_target} where it was run (else the largest N, and the target is "
             f"not judged), and judged only when the 1-minute load stayed <= {LOAD_LIMIT:g} (else 'not judged'). "
             "Ratios are against peers in the same run.", "",
             "| target | figure | verdict |", "|---|---|---|"]
    for workload, what in (("l2", "l2 (F ≥ 0)"), ("l2-hill", "l2 with Hill bounds"), ("search", "63-subset search")):
        rows = results.get(workload)
        limit = TARGETS[workload]
        unit = "µs per target" if workload == "search" else "µs per problem"
        if not rows:
            lines.append(f"| {what} ≤ {limit} {unit} at N = 1e5 | not run | – |")
            continue
        big = max(r["n"] for r in rows)
        ex = _exact_row(rows, big)
        judged = big == n_target
        lines.append(f"| {what} ≤ {limit} {unit} at N = 1e5 | {ex['us']:.3g} {unit} at N = {big} "
                     f"({ex['us'] / limit:.3g}× the target) | {verdict(ex['us'] <= limit, judged)} |")
        if workload == "l2":
            for name, k in (("proxsuite-batch", 100), ("daqp-api", 20)):
                other = next((r for r in rows if r["contender"] == name and r["n"] == big), None)
                if other is None or not np.isfinite(other["us"]):
                    lines.append(f"| exact ≥ {k}× faster than {name} | not measured | – |")
                    continue
                ratio = other["us"] / ex["us"]
                lines.append(f"| exact ≥ {k}× faster than {name} (l2, same run) | {ratio:.3g}× "
                             f"({other['us']:.3g} µs vs {ex['us']:.3g} µs at N = {big}, {other['cap']} cases timed) | "
                             f"{verdict(ratio >= k, judged)} |")
    mem = []
    for workload, rows in results.items():
        big = max(r["n"] for r in rows)
        ex = _exact_row(rows, big)
        if ex is not None and np.isfinite(ex["peak"]):
            mem.append(f"{workload} {ex['peak'] / 1e6:.3g} MB ({ex['peak'] / big:.0f} B/problem)")
    lines.append(f"| peak memory (no number in issue 9; tracemalloc peak of one exact call at the largest N) | "
                 f"{'; '.join(mem) or '–'} | reported |")
    cold = next((v for k, v in (compile_t or {}).items() if k.startswith("cold")), None)
    for j, what in ((1, "first solve_batch"), (2, "first search_batch")):
        if cold is None:
            lines.append(f"| {what} after install (cold) ≤ {COLD_TARGET:g} s | not measured (--quick) | – |")
        else:
            lines.append(f"| {what} after install (cold) ≤ {COLD_TARGET:g} s | {fmt(cold[j], '.1f')} s, import "
                         f"{fmt(cold[0], '.1f')} s | {verdict(cold[j] <= COLD_TARGET)} |")
    return lines + [""]


def report(path, results, compile_t, one_us, args, load=None):
    import importlib.metadata as md

    def ver(p):
        try:
            return md.version(p)
        except md.PackageNotFoundError:
            return "?"
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=str(ROOT))
    load_txt = " " + " ".join(load.lines())
    lines = ["# Exact engine benchmark (issues 9 and 18)", "",
             f"Generated {datetime.now(timezone.utc).isoformat(timespec='seconds')} by `benchmarks/bench_exact.py`"
             f" at commit {commit.stdout.strip() or '?'} on {platform.platform()}, {platform.processor() or '?'}, "
             f"{os.cpu_count()} CPUs, Python {platform.python_version()}; numpy {ver('numpy')}, numba {ver('numba')}, "
             f"clarabel {ver('clarabel')}, cvxpy {ver('cvxpy')}, qpsolvers {ver('qpsolvers')}, daqp {ver('daqp')}, "
             f"piqp {ver('piqp')}, proxsuite {ver('proxsuite')}, scipy {ver('scipy')}.{load_txt}", "",
             f"Command: `python benchmarks/bench_exact.py {' '.join(args.argv)}`. Sizes {args.sizes}; the exact engine "
             f"best of {args.repeats}, {args.threads} threads for it and ProxSuite"
             f"{' (quick run)' if args.quick else ''}. Per-case contenders run on at most {args.cap} cases "
             f"(cvxpy+clarabel {50 if args.quick else 300}) and at most about {args.budget:g} s per contender and N "
             "(the 'cases timed' and 'best of' columns say what was run); their inputs (scaling, P, q, stacked "
             "bounds) are built before the clock starts, so their time is the solver call alone. "
             "µs = wall time per problem; ratio = µs / exact's µs at the same N.", ""]
    lines += target_lines(results, load, compile_t)
    lines += ["## Compile time of the engine (fresh processes)", "",
              "Cold, the first case and the first target are answered by the engine's interpreted kernels "
              "(nothing compiled yet); the batches after them compile the entry points (announced on the terminal).",
              "", "| run | " + " | ".join(COMPILE_COLUMNS) + " |", "|---" * (len(COMPILE_COLUMNS) + 1) + "|"]
    for label, figures in compile_t.items():
        lines.append(f"| {label} | " + " | ".join(fmt(v, '.2f') for v in figures) + " |")
    if not any(k.startswith("cold") for k in compile_t):
        lines.append("| cold | not measured (--quick) |" + " |" * (len(COMPILE_COLUMNS) - 1))
    lines += ["", f"`solve_one` (N = 1, fallback off): {one_us:.1f} µs per call.", ""]
    for workload, rows in results.items():
        lines += [f"## {workload}", "", "| contender | N | cases timed | best of | µs / problem | ratio | max rel diff | "
                  "solved | peak MB | note |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(rows, key=lambda r: (r["n"], r["contender"] != "exact", r["us"])):
            lines.append(f"| {r['contender']} | {r['n']} | {r['cap']} | {r['reps']} | {fmt(r['us'])} | {fmt(r['ratio'])} | "
                         f"{fmt(r['diff'], '.1e')} | {r['ok']:.1%} | {fmt(r['peak'] / 1e6 if np.isfinite(r['peak']) else None)} "
                         f"| {r.get('note', '')} |")
        lines.append("")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", help="Markdown file to write")
    parser.add_argument("--sizes", default="100,1000,10000,100000")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--cap", type=int, default=2000, help="cases timed for per-case contenders")
    parser.add_argument("--budget", type=float, default=10.0,
                        help="about this many s per per-case contender and N (fewer cases / repeats beyond)")
    parser.add_argument("--workloads", default=",".join(WORKLOADS))
    parser.add_argument("--quick", action="store_true",
                        help="small caps and budget, no cold-compile run: to check the script works")
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    import logging

    logging.disable(logging.WARNING)
    sizes = [int(s) for s in args.sizes.split(",")]
    workloads = [w.strip() for w in args.workloads.split(",") if w.strip()]
    unknown = sorted(set(workloads) - set(WORKLOADS))
    if unknown or not sizes or min(sizes) < 1:
        parser.error(f"workloads must be among {', '.join(WORKLOADS)} (got {', '.join(unknown)}) and sizes >= 1"
                     if unknown else "sizes must be positive integers")
    cap = min(args.cap, 200) if args.quick else args.cap
    if args.quick:
        args.budget = min(args.budget, 1.0)
    args.cap = cap
    load = LoadRecord()
    t_start = time.perf_counter()

    def progress(msg):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {msg}", file=sys.stderr, flush=True)

    cases = make_cases(max(sizes))
    progress("compiling / loading the kernels")
    from eomopt.exact import drivers, jit, search

    jit.compiled_only(drivers.solve_cases, drivers.solve_one_packed, search.search_cases)  # time machine code
    solve_batch(cases[0][:2], cases[1][:2], fallback=None)  # compile / load the kernels before timing
    search_batch(cases[0][:2], cases[1][:2])
    results = {}
    for workload in workloads:
        progress(f"{workload} …")
        results[workload] = run_workload(workload, cases, sizes, args.repeats, args.threads, cap, args.quick,
                                         args.budget)
    progress("compile times …")
    compile_t = compile_times(cold=not args.quick)
    one_us = solve_one_overhead(cases, args.repeats)
    report(args.output, results, compile_t, one_us, args, load=load.finish())
    progress(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
