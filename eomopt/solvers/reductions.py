r"""Reductions: transformations of a Program that a backend's answer is mapped back through.

As in cvxpy (``cvxpy/reductions/reduction.py``), a reduction has two halves:
``apply(program) -> (program', inverse_data)`` and ``invert(raw, inverse_data) -> raw``,
where ``raw`` is a :class:`~eomopt.solvers.raw.RawResult` of ``program'`` and the result is
one of ``program``. :class:`Chain` composes them. Two are written here, once, for every
backend:

:class:`DropFixed` removes the variables with lower = upper (switched-off muscles,
F_i = 0, and their binaries): their values are moved into b, d, r and the constant, rows
of C and R left without a variable are dropped (an empty row of R adds ½ r_i² to the
constant; an empty row of C with d_i >= 0 is always satisfied).

:class:`Scale` makes the program unit-free. With f_s a force scale (N), the continuous
variables become x̂ = x / f_s (integers are not scaled); the equality rows are divided by
t_s = g_s f_s with g_s = max |A_ij| (so Â = A / g_s, b̂ = b / (g_s f_s): the moment matrix
and the torque of the paper, made dimensionless), each inequality row by its largest
coefficient, and the objective by o_s = σ², σ = max(ρ_s, √max_j |q_j D_j|) with
ρ_s = max |R_ij D_j| / √2 (so that the scaled objective of ``l2`` is ‖x̂‖² exactly, and a
linear term that dominates, as ρ of ``elastic`` does for tiny forces, scales the quadratic
one down instead of overflowing):

.. math::

    \hat R = R D / \sigma,\quad \hat r = r / \sigma,\quad \hat q = q D / \sigma^2,\quad
    \hat\ell = \ell / D,\quad \hat u = u / D .

The constraints are equivalent and the objective is divided by a positive constant, so
minimisers are unchanged. f_s is the largest of |b|∞ / g_s (the force that makes the
torque with the largest moment arm), |r|∞ / max|R| (the same for ``nnls``) and the largest
finite lower bound (passive forces); 1 N for a homogeneous program (b = r = 0, no lower
bound), which every scale solves alike. Every factor is formed as a ratio before it
multiplies data (never f_s², never a squared norm), so torques from 1e-200 to 1e160 N·m,
and strengths from 1e-12 to 1e9, neither overflow nor underflow; a program whose scaled
data are still not finite is refused with an InputError.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from eomopt.errors import InputError
from eomopt.formulations.program import Program, max_abs
from eomopt.solvers.raw import Duals, RawResult

_SQRT2 = float(np.sqrt(2.0))
_TINY = np.finfo(float).tiny
_HUGE = np.finfo(float).max


class Reduction:
    """A transformation of Programs (see the module docstring)."""

    def apply(self, program: Program) -> tuple[Program, object]:  # pragma: no cover - abstract
        """The transformed program and what :meth:`invert` needs."""
        raise NotImplementedError

    def invert(self, raw: RawResult, inverse_data) -> RawResult:  # pragma: no cover - abstract
        """A RawResult of the transformed program mapped back to the original one."""
        raise NotImplementedError


class Chain(Reduction):
    """Reductions applied in order, inverted in reverse order."""

    def __init__(self, reductions):
        self.reductions = tuple(reductions)

    def apply(self, program):
        data = []
        for red in self.reductions:
            program, inv = red.apply(program)
            data.append(inv)
        return program, tuple(data)

    def invert(self, raw, inverse_data):
        for red, inv in zip(reversed(self.reductions), reversed(inverse_data)):
            raw = red.invert(raw, inv)
        return raw

    def __repr__(self):
        return f"Chain({', '.join(type(r).__name__ for r in self.reductions)})"


# --- drop fixed variables -------------------------------------------------------------
@dataclass(frozen=True)
class _DropData:
    n: int
    free: np.ndarray
    values: np.ndarray   # x of the original program at the fixed variables (NaN elsewhere)
    kept_ineq: np.ndarray
    n_ineq: int


class DropFixed(Reduction):
    """Remove the variables with lower = upper (see the module docstring)."""

    def apply(self, program):
        fixed = program.lower == program.upper
        if not fixed.any():
            return program, None
        free = ~fixed
        xf = program.lower[fixed]
        constant = program.constant + float(program.q[fixed] @ xf)
        b = program.b - program.A[:, fixed] @ xf
        R, r = program.R[:, free], program.r - program.R[:, fixed] @ xf
        if R.shape[0]:
            empty = ~np.any(R != 0, axis=1)
            constant += 0.5 * float(r[empty] @ r[empty])
            R, r = R[~empty], r[~empty]
        C, d = program.C[:, free], program.d - program.C[:, fixed] @ xf
        kept = np.any(C != 0, axis=1) | (d < 0)  # an empty row with d < 0 stays: it makes the program infeasible
        C, d = C[kept], d[kept]
        integ = program.integrality[free]
        kind = program.kind
        if kind in ("miqp", "milp") and not integ.any():
            kind = "qp" if R.shape[0] else "lp"
        reduced = Program.trusted(
            q=program.q[free], A=program.A[:, free], b=b, lower=program.lower[free], upper=program.upper[free],
            R=R, r=r, C=C, d=d, integrality=integ, constant=constant, kind=kind,
            labels=tuple(lab for lab, f in zip(program.labels, free) if f),
        )
        if program.separable:  # removing columns keeps at most one non-zero per row of R
            reduced.__dict__["_sep"] = True
        values = np.full(program.n, np.nan)
        values[fixed] = xf
        return reduced, _DropData(program.n, free, values, kept, program.n_ineq)

    def invert(self, raw, inv):
        if inv is None:
            return raw
        x = None
        if raw.x is not None:
            x = inv.values.copy()
            x[inv.free] = raw.x
        duals = raw.duals
        if duals is not None:
            ineq = None
            if duals.ineq is not None:
                ineq = np.zeros(inv.n_ineq)
                ineq[inv.kept_ineq] = duals.ineq
            bound = None
            if duals.bound is not None:
                bound = np.full(inv.n, np.nan)  # a fixed variable's multiplier is not computed
                bound[inv.free] = duals.bound
            duals = Duals(eq=duals.eq, ineq=ineq, bound=bound)
        return replace(raw, x=x, duals=duals)


# --- scaling ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ScaleData:
    """What :meth:`Scale.invert` needs, and the scales themselves.

    Attributes:
        D: per-variable scale (f_s for continuous variables, 1 for integers; the number f_s
            when there is no integer variable).
        force: f_s (units of x, N for forces).
        eq_scale: t_s, the divisor of the equality rows (units of b, N·m).
        ineq_scale: the divisor of each inequality row.
        obj_factors: the objective divisor o_s as a product of two factors (o_s = a·b,
            kept apart so that o_s itself is never formed).
    """

    D: np.ndarray
    force: float
    eq_scale: float
    ineq_scale: np.ndarray
    obj_factors: tuple[float, float]

    def objective(self, scaled_value: float) -> float:
        """The original objective from the scaled one: o_s · value (inf only if it is out of range)."""
        a, b = self.obj_factors
        with np.errstate(over="ignore", under="ignore"):
            return float(a * (b * scaled_value))


_max_abs = max_abs


_EMPTY = np.zeros(0)


def _check_finite(A=_EMPTY, b=_EMPTY, R=_EMPTY, r=_EMPTY, q=_EMPTY, constant=0.0, C=_EMPTY, d=_EMPTY):
    """Refuse scaled data that are not finite (one sum first: only an overflow of it looks further)."""
    if math.isfinite(sum(float(np.add.reduce(v, axis=None)) for v in (A, b, R, r, q, C, d) if v.size) + constant):
        return
    for name, arr in (("A", A), ("b", b), ("R", R), ("r", r), ("q", q), ("C", C), ("d", d),
                      ("constant", np.array([constant]))):
        if not np.isfinite(arr).all():
            raise InputError(f"the scaled problem has non-finite {name}: its magnitudes span more than "
                             "double precision can hold; give torques, moment arms and forces of sane magnitude")


def _check_scale(name: str, value: float) -> float:
    if not (_TINY <= value <= _HUGE):
        raise InputError(f"the problem's {name} scale is {value:.3g}, outside the range of double precision "
                         f"({_TINY:.1e} to {_HUGE:.1e}); give torques, moment arms and forces of sane magnitude")
    return value


class Scale(Reduction):
    """Make a program unit-free (see the module docstring)."""

    def apply(self, program):
        integ = program.integrality
        if integ.any():
            return self._apply_mixed(program)
        # No integer variable: every scale is one number, and each array is multiplied by one ratio.
        lower, A, R, q = program.lower, program.A, program.R, program.q
        f = max((abs(v) for v in lower.tolist() if abs(v) < math.inf), default=0.0)
        g = _max_abs(A)
        if g > 0:
            f = max(f, _max_abs(program.b) / g)
        gr = _max_abs(R)
        if gr > 0:
            f = max(f, _max_abs(program.r) / gr)
        f = _check_scale("force", f) if f > 0 else 1.0
        # Scalars are Python floats (their overflow is a silent inf that _check_scale catches); each array
        # is multiplied by one of them, and no product can leave double precision (see below).
        if g > 0:
            t = _check_scale("torque", _check_scale("moment", g) * f)
            A, b = A * (1.0 / g), program.b * (1.0 / t)
        else:
            A, b, t = A.copy(), program.b.copy(), 1.0
        sigma = max(gr * f / _SQRT2, math.sqrt(_max_abs(q) * f)) or 1.0
        _check_scale("objective", sigma)
        ratio = f / sigma
        R, r = R * ratio, program.r * (1.0 / sigma)
        q = q * (ratio / sigma)
        constant = (program.constant / sigma) / sigma
        lo = lower * (1.0 / f)
        hi = program.upper  # all +inf unless some bound is finite
        if program.upper_bounded:
            with np.errstate(over="ignore"):  # a bound beyond f_s·1e308 becomes +inf: no bound, as it is
                hi = hi * (1.0 / f)
        C, d, s = program.C, program.d, _EMPTY
        if program.n_ineq:
            with np.errstate(over="ignore", invalid="ignore"):
                CD = C * f
                s = np.max(np.abs(CD), axis=1)
                s = np.where(s > 0, s, 1.0)
                C, d = CD / s[:, None], d / s
        # By the choice of f_s and σ every scaled entry of A, b, R, r and q is at most √2 in size, so
        # only the constant and the inequality rows can leave double precision.
        _check_finite(constant=constant, C=C, d=d)
        scaled = Program.trusted(q=q, A=A, b=b, lower=lo, upper=hi, R=R, r=r, C=C, d=d,
                                 integrality=integ, constant=constant, kind=program.kind, labels=program.labels)
        scaled.__dict__["_sep"] = program.separable  # scaling keeps the sparsity of R
        return scaled, ScaleData(f, f, t, s, (sigma, sigma))

    def _apply_mixed(self, program):
        """The same with integer variables, which keep their scale (D = 1 for them)."""
        integ = program.integrality
        cont = ~integ
        A, R, lower = program.A, program.R, program.lower[cont]
        finite = np.abs(lower)
        f = float(finite.max(where=finite < np.inf, initial=0.0))
        g = _max_abs(A[:, cont])
        if g > 0:
            f = max(f, _max_abs(program.b) / g)
        gr = _max_abs(R[:, cont])
        if gr > 0:
            f = max(f, _max_abs(program.r) / gr)
        f = _check_scale("force", f) if f > 0 else 1.0
        D = np.where(integ, 1.0, f)
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            if g > 0:
                t = _check_scale("torque", _check_scale("moment", g) * f)
                A = A * (np.where(integ, 1.0 / f, 1.0) / g)
                b = program.b * (1.0 / t)
            else:
                A, b, t = A.copy(), program.b.copy(), 1.0
            if program.n_ineq:
                CD = program.C * D
                s = np.max(np.abs(CD), axis=1)
                s = np.where(s > 0, s, 1.0)
                C, d = CD / s[:, None], program.d / s
            else:
                C, d, s = program.C, program.d, _EMPTY
            RD, qD = R * D, program.q * D
            # σ² = o_s: the larger of the quadratic scale ρ_s² and the linear scale max|q D|, compared
            # as ρ_s against √max|q D| so that neither square is formed.
            sigma = max(_max_abs(RD) / _SQRT2, float(np.sqrt(_max_abs(qD)))) or 1.0
            _check_scale("objective", sigma)
            R, r = RD / sigma, program.r / sigma
            q = (qD / sigma) / sigma
            constant = (program.constant / sigma) / sigma
            lo, hi = program.lower / D, program.upper / D
        _check_finite(A, b, R, r, q, constant, C, d)
        scaled = Program.trusted(q=q, A=A, b=b, lower=lo, upper=hi, R=R, r=r, C=C, d=d, integrality=integ,
                                 constant=constant, kind=program.kind, labels=program.labels)
        scaled.__dict__["_sep"] = program.separable
        return scaled, ScaleData(D, f, t, s, (sigma, sigma))

    def invert(self, raw, inv: ScaleData):
        x = None if raw.x is None else raw.x * inv.D
        duals = raw.duals
        if duals is not None:
            a, b = inv.obj_factors
            mixed = not isinstance(inv.D, float)
            if mixed or duals.ineq is not None:
                with np.errstate(over="ignore", under="ignore", invalid="ignore"):
                    eq = None if duals.eq is None else duals.eq * ((a / inv.eq_scale) * b)
                    ineq = None if duals.ineq is None else (duals.ineq * (a / inv.ineq_scale)) * b
                    bound = None if duals.bound is None else (duals.bound * (a / inv.D)) * b
            else:  # one factor per array, formed as Python floats (an overflow there is a silent inf)
                eq = None if duals.eq is None else duals.eq * ((a / inv.eq_scale) * b)
                ineq = None
                bound = None if duals.bound is None else duals.bound * ((a / inv.D) * b)
            duals = Duals(eq=eq, ineq=ineq, bound=bound)
        return RawResult(x, raw.status, raw.raw_status, duals, raw.time_s, raw.build_time_s, raw.message)
