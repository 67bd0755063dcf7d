"""Batch drivers: for each case, scale → solve → certify → unscale, in one compiled loop.

:func:`solve_cases` processes the cases ``start <= c < stop`` of its arrays, allocates
its work arrays once (:mod:`eomopt.exact.layout`), releases the GIL
(:mod:`eomopt.exact.jit`) and writes into preallocated outputs, so
:mod:`eomopt.exact.parallel` can run chunks on threads. One driver serves every
formulation (the formulation is a runtime code), so a process compiles it once.

Inputs are SI arrays: G (N, 3, 6) N·m per unit F, T (N, 3) N·m, lower / upper (N, 6) N,
active (N, 6) bool, f0 / weights (N, 6), rho (N,) N; lower … weights may be one (1, 6) row
and rho one (1,) value for every case. Outputs (SI): forces (N, 6) N,
objective (N,), multipliers (N, 3) in objective units per N·m, status (N,) int8
(:data:`STATUS_NAMES`), certified (N,) bool, figures (N, 5) (the KKT figures of
:mod:`eomopt.exact.certify`, dimensionless), farkas (N, 3) unit certificate or NaN,
farkas_gap (N,) N·m (a proven lower bound on ‖G F − T‖ for infeasible cases), residual
(N, 3) N·m = G F − T, steps (N,) int16 (Newton steps / bases tried / nnls iterations) and
method (N,) int8 (:data:`eomopt.exact.qp.METHOD_NEWTON` …).
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.exact.certify import lsq_figures
from eomopt.exact.jit import entry, jit
from eomopt.exact.layout import D_A, D_B, D_EPS, D_P, D_Q, IW_K, W_FIG, W_LAM, W_X, new_work
from eomopt.exact.lp import LP_INFEASIBLE, LP_OPTIMAL, lp_case
from eomopt.exact.lsq import LSQ_OK, bvls
from eomopt.exact.qp import FAST_SPREAD, METHOD_NEWTON, METHOD_NONE, QP_INFEASIBLE, QP_OPTIMAL, qp_case
from eomopt.exact.scaling import (
    ELASTIC,
    L1,
    NNLS,
    SCALE_OK,
    _pow2,
    ldexp,
    load_case,
    objective_coefficients,
    scale_case,
)

#: Status codes written by the drivers, in code order (eomopt's status vocabulary).
STATUS_NAMES = ("optimal", "infeasible", "not_converged", "error")
OPTIMAL, INFEASIBLE, NOT_CONVERGED, ERROR = 0, 1, 2, 3
#: Cases per process answered by the interpreted kernels before the drivers compile
#: (:func:`eomopt.exact.jit.runner`): about a millisecond each, against a minute of compile.
INTERPRET_CASES = 400


@jit
def _linear_term_dominates(D, am):
    """max_i q_i / p_i > FAST_SPREAD: the quadratic term is below rounding next to the linear one."""
    for i in range(D.shape[1]):
        if (am >> i) & 1 and abs(D[D_Q, i]) > FAST_SPREAD * D[D_P, i]:
            return True
    return False


#: The magnitudes a case may have (:data:`eomopt.exact.validate.TINY` and ``HUGE``, copied: numba
#: compiles globals in, and the cache stamp covers the kernels' own constants).
TINY = 2.2250738585072014e-308
HUGE = 1.7976931348623157e308


@jit
def outside_range(c, G, T, lower):
    """Whether case c's magnitudes leave double precision: the rule of
    :func:`eomopt.exact.validate.out_of_range` (which words the message), the same float
    operations for one case, in the compiled loop instead of a numpy pass over the batch."""
    g = 0.0
    for r in range(3):
        for i in range(6):
            g = max(g, abs(G[c, r, i]))
    t = max(abs(T[c, 0]), max(abs(T[c, 1]), abs(T[c, 2])))
    low = 0.0
    cl = c if lower.shape[0] > 1 else 0
    for i in range(6):
        v = lower[cl, i]
        if abs(v) < np.inf:
            low = max(low, abs(v))
    f = max(low, t / g if g > 0.0 else 0.0)
    gf = g * f
    if g > 0.0 and not (g >= TINY and g <= HUGE):
        return True
    if f > 0.0 and not (f >= TINY and f <= HUGE):
        return True
    return g > 0.0 and f > 0.0 and not (gf >= TINY and gf <= HUGE)


@jit
def _error_case(c, forces, objective, multipliers, status, certified, figures, farkas, farkas_gap, residual):
    for i in range(forces.shape[1]):
        forces[c, i] = np.nan
    for a in range(3):
        multipliers[c, a] = np.nan
        farkas[c, a] = np.nan
        residual[c, a] = np.nan
    for j in range(5):
        figures[c, j] = np.nan
    objective[c] = np.nan
    farkas_gap[c] = np.nan
    status[c] = ERROR
    certified[c] = False


@entry(about="20-45 s", interpret=INTERPRET_CASES)
def solve_cases(start, stop, code, tie, G, T, lower, upper, active, f0, weights, rho, forces, objective,
                multipliers, status, certified, figures, farkas, farkas_gap, residual, steps, method):
    """Cases start..stop of one formulation (module docstring): QP for L2 / ACTIVATION /
    ELASTIC, LP for L1, bounded least squares for NNLS (tie-break ``tie``).

    For nnls the objective written is ‖G F − T‖² ((N·m)², without the tie-break, as
    eomopt's formulation reports it) and the multipliers are NaN (no equality).
    """
    D, W, IW = new_work()
    n = D.shape[1]
    for c in range(start, stop):
        am = load_case(c, G, T, lower, upper, active, f0, weights, D)
        etau, gs = scale_case(D, IW, am)
        sc, E = objective_coefficients(code, D, IW, am, rho[c if rho.shape[0] > 1 else 0], tie, gs)
        if sc != SCALE_OK:
            _error_case(c, forces, objective, multipliers, status, certified, figures, farkas, farkas_gap,
                        residual)
            method[c] = METHOD_NONE
            continue
        if code == NNLS:
            res, its = bvls(D, W, IW, am, D_EPS, W_X)
            ok = lsq_figures(D, W, am, W_X, D_EPS, W_FIG) and res == LSQ_OK
            for a in range(6):
                W[W_LAM, a] = np.nan
            res = QP_OPTIMAL if ok else 2
            meth = METHOD_NEWTON
            fval = 0.0
            for a in range(3):
                s = -D[D_B, a]
                for i in range(n):
                    if (am >> i) & 1:
                        s += D[D_A + a, i] * W[W_X, i]
                fval += s * s
            E = 2 * etau
        elif code == L1:
            res, its, meth = lp_case(D, W, IW, am)
            if res == LP_OPTIMAL:
                res = QP_OPTIMAL
            elif res == LP_INFEASIBLE:
                res = QP_INFEASIBLE
        else:
            res = -1
            if code == ELASTIC and _linear_term_dominates(D, am):
                # ρ far above the forces: the QP is its LP to within rounding; the LP's vertex,
                # certified against the QP's own KKT conditions, is then the exact answer
                res, its, meth = lp_case(D, W, IW, am)
                res = QP_OPTIMAL if res == LP_OPTIMAL else (QP_INFEASIBLE if res == LP_INFEASIBLE else -1)
            if res < 0:
                res, its, meth = qp_case(D, W, IW, am, False)
        steps[c] = its
        method[c] = meth
        infeasible = res == QP_INFEASIBLE
        if code != NNLS:
            fval = 0.0
            if not infeasible:
                for i in range(n):
                    if (am >> i) & 1:
                        xi = W[W_X, i]
                        fval += 0.5 * D[D_P, i] * xi * xi + D[D_Q, i] * xi
            else:
                fval = np.nan
        # unscale into the outputs (written out here: a call would pass ten arrays)
        finite = True
        for i in range(n):
            xi = W[W_X, i]
            if (am >> i) & 1:
                fk = _pow2(IW[IW_K, i])
                f = xi * fk if fk > 0.0 else math.ldexp(xi, IW[IW_K, i])
                forces[c, i] = f
                if not (abs(f) < np.inf) and not math.isnan(xi):
                    finite = False
            else:
                forces[c, i] = np.nan if infeasible else 0.0
        ft, fl = _pow2(etau), _pow2(E - etau)
        for a in range(3):
            s = -D[D_B, a]
            for i in range(n):
                if (am >> i) & 1:
                    s += D[D_A + a, i] * W[W_X, i]
            residual[c, a] = s * ft if ft > 0.0 else math.ldexp(s, etau)
            multipliers[c, a] = W[W_LAM, a] * fl if fl > 0.0 else math.ldexp(W[W_LAM, a], E - etau)
            farkas[c, a] = W[W_LAM, 3 + a]
        objective[c] = ldexp(fval, E)
        for j in range(5):
            figures[c, j] = W[W_FIG, j] if not infeasible else np.nan
        farkas_gap[c] = ldexp(W[W_FIG, 4], etau) if infeasible else np.nan
        if not finite:
            status[c] = ERROR
            certified[c] = False
        elif res == QP_OPTIMAL:
            status[c] = OPTIMAL
            certified[c] = True
        elif infeasible:
            status[c] = INFEASIBLE
            certified[c] = True
        else:
            status[c] = NOT_CONVERGED
            certified[c] = False
        if outside_range(c, G, T, lower):  # the command line's magnitude rule: no answer
            for i in range(n):
                forces[c, i] = np.nan
            for a in range(3):
                multipliers[c, a] = np.nan
                residual[c, a] = np.nan
            objective[c] = np.nan
            status[c] = ERROR
            certified[c] = False


__all__ = ["ERROR", "INFEASIBLE", "L1", "NOT_CONVERGED", "OPTIMAL", "STATUS_NAMES", "solve_cases"]


#: Layout of the packed input of :func:`solve_one_packed`: G (18, row-major), T (3), lower,
#: upper, active (as 0/1), f0, weights (6 each), rho, formulation code, tie-break.
ONE_IN = 59
#: Layout of its output: forces (6), objective, multipliers (3), figures (5), farkas (3),
#: farkas_gap, residual (3), status, certified, steps, method.
ONE_OUT = 26
#: Input error codes of :func:`solve_one_packed` (0: none), in the order of the checks.
ONE_ERRORS = ("", "G must be finite", "torque must be finite", "lower bounds must be finite and >= 0 (N)",
              "upper bounds must satisfy upper >= lower (N, +inf allowed)", "at least one muscle must be active",
              "f0 must be positive and finite", "weights must be positive and finite",
              "rho must be a non-negative number of N")


@entry(about="20-45 s", interpret=INTERPRET_CASES)
def solve_one_packed(inp, out):
    """One case from a packed (ONE_IN,) input into a packed (ONE_OUT,) output (for solve_one).

    Validates the input first (returns an index into ONE_ERRORS, 0 when valid), then runs
    :func:`solve_cases` on it: two array arguments keep the call overhead to a minimum.
    """
    for j in range(21):
        if not (abs(inp[j]) < np.inf):
            return 1 if j < 18 else 2
    anyact = False
    for i in range(6):
        lo, up = inp[21 + i], inp[27 + i]
        if not (lo >= 0.0 and lo < np.inf):
            return 3
        if not (up >= lo):
            return 4
        anyact = anyact or inp[33 + i] != 0.0
        if not (inp[39 + i] > 0.0 and inp[39 + i] < np.inf):
            return 6
        if not (inp[45 + i] > 0.0 and inp[45 + i] < np.inf):
            return 7
    if not anyact:
        return 5
    if not (inp[51] >= 0.0 and inp[51] < np.inf):
        return 8
    G = inp[0:18].reshape((1, 3, 6))
    T = inp[18:21].reshape((1, 3))
    lower = inp[21:27].reshape((1, 6))
    upper = inp[27:33].reshape((1, 6))
    active = np.empty((1, 6), dtype=np.bool_)
    for i in range(6):
        active[0, i] = inp[33 + i] != 0.0
    f0 = inp[39:45].reshape((1, 6))
    weights = inp[45:51].reshape((1, 6))
    rho = inp[51:52]
    status, certified = np.empty(1, dtype=np.int8), np.empty(1, dtype=np.bool_)
    steps, method = np.zeros(1, dtype=np.int16), np.empty(1, dtype=np.int8)
    figures = np.empty((1, 5))
    solve_cases(0, 1, int(inp[52]), inp[53], G, T, lower, upper, active, f0, weights, rho,
                out[0:6].reshape((1, 6)), out[6:7], out[7:10].reshape((1, 3)), status, certified, figures,
                out[15:18].reshape((1, 3)), out[18:19], out[19:22].reshape((1, 3)), steps, method)
    for j in range(5):
        out[10 + j] = figures[0, j]
    out[22] = status[0]
    out[23] = 1.0 if certified[0] else 0.0
    out[24] = steps[0]
    out[25] = method[0]
    return 0
