"""The one result type of every solve, for one case or many, and the recomputed figures its
status is settled from (by the one checker, :func:`eomopt.solvers.assess.assess`).

A solver's status is never trusted alone. From the returned forces eomopt recomputes the
achieved torque G F, the torque residual, the bound violation and the formulation's
objective; it certifies optimality by a duality gap it computes itself and proves
infeasibility by a Farkas certificate (:mod:`eomopt.solvers.certificates`). Every check
is relative (scale-invariant): |G F − T| against |T|, bound violations against the
problem's force scale, the gap in the scaled units of the program.

:class:`Solution` is batch-native, like scipy's ``OptimizeResult`` with array fields: one
class holds one case (batch shape ``()``: ``forces`` (6,), ``status`` a str, ``residual_Nm``
a float) or N cases (batch shape ``(N,)``: ``forces`` (N, 6), ``status`` an (N,) array of
str, ``residual_Nm`` (N,)). ``sol[i]`` is the one-case Solution of case i, ``len(sol)``
and iteration go over the cases, ``sol.ok`` is a bool (one case) or an (N,) bool array.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from eomopt.checks import column_norms, safe_norm, within_rtol  # noqa: F401 - safe_norm: part of this module's API
from eomopt.formulations.base import SUPPORT_RTOL
from eomopt.model.muscles import MUSCLES, N_MUSCLES, subset_label
from eomopt.tables import SOLVE

#: Statuses a Solution can carry, with their meanings.
STATUSES = {
    "optimal": "feasible to rtol and optimal: a duality gap <= rtol certifies it (certified = True); for "
               "mixed-integer programs feasibility and integrality are checked and optimality is the solver's "
               "word (certified = False)",
    "inaccurate": "the solver's answer failed a recomputed check: torque, bounds, integrality or optimality gap",
    "infeasible": "proven: a Farkas certificate shows that no admissible forces reach the torque "
                  "(certificate_gap_Nm is a proven lower bound on |G F - T|)",
    "not_converged": "the solver stopped without a usable answer (no solution, iteration limit, or an "
                     "infeasibility claim that eomopt could not prove)",
    "error": "the solver raised, or returned malformed values (NaN, inf, a wrong shape)",
    "torque_not_met": "closed form: G F != T (T outside the range of the columns used)",
    "bounds_violated": "closed form: F breaks F >= 0 or the Hill bounds (reported, never clipped)",
}

#: Relative tolerance on |G F - T| / |T|, on bound violations / force scale and on the duality gap.
DEFAULT_RTOL = 1e-6

#: The Solution's fields by kind: text, float and bool per case, and vectors (width per case).
_TEXT = ("formulation", "solver", "solver_version", "status", "solver_status", "message")
_FLOAT = ("residual_Nm", "bound_violation_N", "objective", "residual_rel", "optimality_gap", "certificate_gap_Nm",
          "build_time_s", "solve_time_s")
_VECTOR = {"forces": N_MUSCLES, "torque_target": 3, "torque_achieved": 3, "certificate": 3}
#: The 2^6 supports, indexed by their bit code Σ 2^i (muscle i in the support): tuples and labels.
_BITS = 1 << np.arange(N_MUSCLES)


def _objects(values) -> np.ndarray:
    """A 1-d object array of ``values`` (tuples kept whole, never broadcast)."""
    arr = np.empty(len(values), dtype=object)
    for i, v in enumerate(values):
        arr[i] = v
    return arr


_SUPPORTS = _objects([tuple(i for i in range(N_MUSCLES) if code >> i & 1) for code in range(1 << N_MUSCLES)])
_LABELS = {s: subset_label(s) for s in _SUPPORTS}
_CODES = {s: code for code, s in enumerate(_SUPPORTS)}
#: pandas dtypes of the table dtypes (as :meth:`eomopt.tables.Table.frame` writes them).
_PD_TYPES = {"str": object, "float": "float64", "int": "int64", "bool": "bool"}


def support_mask(forces) -> np.ndarray:
    """(…, 6) bool: muscles whose force exceeds SUPPORT_RTOL times the case's largest force (none when F = 0
    or not finite)."""
    mags = np.abs(np.asarray(forces, dtype=float))
    top = mags.max(axis=-1, keepdims=True, initial=0.0)
    return (mags > SUPPORT_RTOL * top) & np.isfinite(top) & (top > 0)


def support_of(forces: np.ndarray) -> tuple[int, ...]:
    """Muscles whose force exceeds SUPPORT_RTOL times the largest force (none when F = 0)."""
    return _SUPPORTS[int(support_mask(forces) @ _BITS)]


def _supports_of_masks(mask) -> np.ndarray:
    """(N,) object array of support tuples from an (N, 6) mask (a table look-up, no per-case work)."""
    return _SUPPORTS[np.asarray(mask, dtype=bool) @ _BITS]


@dataclass(frozen=True, eq=False)
class Solution:
    """Forces and everything needed to trust them, for one case or N cases (module docstring).

    The fields below are given per case: for one case as scalars and (6,) / (3,) vectors, for
    N cases as (N,) arrays and (N, 6) / (N, 3) arrays; a scalar given for N cases is repeated
    for each (``formulation="l2"``). The batch shape is that of ``forces`` without its last axis.

    Attributes:
        formulation: formulation name.
        solver: solver name as given (e.g. ``clarabel``, ``qpsolvers:daqp``, ``numpy``).
        solver_version: version string of the solver package.
        status: one of :data:`STATUSES`.
        forces: F per muscle (N), (…, 6), NaN where nothing was returned.
        torque_target: T (N·m), (…, 3).
        torque_achieved: G F (N·m), (…, 3).
        residual_Nm: |G F − T| (N·m).
        bound_violation_N: largest violation of lower <= F <= upper and of the subset (N).
        objective: the formulation's objective recomputed from F (SI units; inf only when
            its value is beyond double precision).
        support: the muscles with non-zero force (:func:`support_of`), as a tuple of muscle
            indices per case: one case a tuple, N cases an (N,) object array of tuples. A (…, 6)
            boolean mask is accepted too; :attr:`support_mask` gives the mask, :attr:`support_label`
            the label (``MR+SR+IR``).
        residual_rel: |G F − T| / |T|; for T = 0, relative to the torque the forces could
            make (Σ |g_i| |F_i|), and 0 for F = 0.
        certified: optimality was certified by eomopt's duality gap (False for
            mixed-integer programs, whose optimality is the solver's word).
        optimality_gap: (f(x) − dual bound) / max(1, |f|) in the program's scaled units;
            NaN when no answer was checked.
        certificate_gap_Nm: for ``infeasible``, y·T − h(y) > 0 of the Farkas certificate
            (N·m), a proven lower bound on |G F − T|; NaN otherwise.
        certificate: the certificate's unit direction y (dimensionless), (…, 3); NaN where there is
            none (None is accepted for none).
        build_time_s: time to build the problem (s), 0 when it was re-used.
        solve_time_s: time inside the solver call (s).
        solver_status: the solver's own status string.
        message: why the status is what it is.

    Raises:
        ValueError: an unknown status, or fields whose shapes do not agree with ``forces``.
    """

    formulation: str
    solver: str
    solver_version: str
    status: str
    forces: np.ndarray
    torque_target: np.ndarray
    torque_achieved: np.ndarray
    residual_Nm: float
    bound_violation_N: float
    objective: float
    support: tuple[int, ...]
    residual_rel: float = float("nan")
    certified: bool = False
    optimality_gap: float = float("nan")
    certificate_gap_Nm: float = float("nan")
    certificate: np.ndarray | None = field(default=None, repr=False)
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    solver_status: str = ""
    message: str = ""

    def __post_init__(self):
        put = object.__setattr__
        forces = np.array(self.forces, dtype=float)
        if forces.ndim not in (1, 2) or forces.shape[-1] != N_MUSCLES:
            raise ValueError(f"Solution: forces must have shape ({N_MUSCLES},) for one case or (N, {N_MUSCLES}) "
                             f"for N cases, got {forces.shape}")
        shape = forces.shape[:-1]
        put(self, "forces", forces)
        for name, width in _VECTOR.items():
            if name == "forces":
                continue
            value = getattr(self, name)
            arr = np.full(shape + (width,), np.nan) if value is None else np.array(value, dtype=float)
            if arr.shape != shape + (width,):
                raise ValueError(f"Solution: {name} must have shape {shape + (width,)} (as forces {forces.shape}), "
                                 f"got {arr.shape}")
            put(self, name, arr)
        for names, kind in ((_TEXT, object), (_FLOAT, float), (("certified",), bool)):
            for name in names:
                put(self, name, _per_case(name, getattr(self, name), shape, kind))
        put(self, "support", _support(self.support, shape))
        bad = {self.status} if not shape else set(self.status.tolist())
        bad -= STATUSES.keys()
        if bad:
            raise ValueError(f"Solution: unknown status {', '.join(map(repr, sorted(bad)))}; expected one of "
                             f"{', '.join(STATUSES)}")

    # --- the batch ------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        """The batch shape: () for one case, (N,) for N cases."""
        return self.forces.shape[:-1]

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("len() of a one-case Solution (batch shape ()); Solution.stack([sol]) makes a batch")
        return self.shape[0]

    def __getitem__(self, index) -> "Solution":
        """``sol[i]``: the one-case Solution of case i; ``sol[slice]`` or ``sol[mask or indices]``: a batch."""
        if not self.shape:
            raise TypeError("a one-case Solution (batch shape ()) cannot be indexed")
        if isinstance(index, (int, np.integer)):
            n = self.shape[0]
            if not -n <= index < n:
                raise IndexError(f"case {index} of a Solution of {n} cases")
            return self._case(int(index))
        if not isinstance(index, slice):
            index = np.asarray(index)
            if index.dtype != bool and index.dtype.kind not in "iu":
                raise TypeError(f"Solution indices must be integers, slices or a bool mask, got {index.dtype}")
        return Solution(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def __iter__(self):
        for i in range(len(self)):
            yield self._case(i)

    def _case(self, i: int) -> "Solution":
        """The one-case Solution of case i (the batch's fields were validated: no second check)."""
        d = self.__dict__
        values = {name: d[name][i].copy() for name in _VECTOR}
        values.update({name: d[name][i] for name in _TEXT})
        values.update({name: float(d[name][i]) for name in _FLOAT})
        values["certified"], values["support"] = bool(d["certified"][i]), d["support"][i]
        case = object.__new__(Solution)
        case.__dict__.update(values)
        return case

    def __repr__(self) -> str:
        if not self.shape:
            return (f"Solution({self.formulation!r}, {self.solver!r}, status={self.status!r}, "
                    f"forces={np.array2string(self.forces, precision=4)})")
        counts = dict(zip(*np.unique(self.status.astype(str), return_counts=True))) if len(self) else {}
        return (f"Solution({len(self)} cases, formulation={sorted(set(self.formulation.tolist()))}, "
                f"solver={sorted(set(self.solver.tolist()))}, status={ {str(k): int(v) for k, v in counts.items()} })")

    @classmethod
    def stack(cls, solutions) -> "Solution":
        """One batch Solution of the cases of ``solutions`` (one-case Solutions or batches), in order; a batch
        Solution is returned as it is."""
        if isinstance(solutions, Solution):
            return solutions if solutions.shape else cls.stack([solutions])
        solutions = list(solutions)
        if not solutions:
            return _empty()
        cols = [s._columns() for s in solutions]
        return cls(**{f.name: np.concatenate([c[f.name] for c in cols]) for f in fields(cls)})

    def updated(self, index, other: "Solution") -> "Solution":
        """A copy of this batch with the cases ``index`` (integer indices) replaced by the cases of ``other``."""
        cols, new = self._columns(), other._columns()
        index = np.asarray(index, dtype=int)
        out = {}
        for name, arr in cols.items():
            arr = arr.copy()
            arr[index] = new[name]
            out[name] = arr
        return Solution(**out)

    def _columns(self) -> dict:
        """Every field as an array with a leading batch axis (one case: of length 1)."""
        if self.shape:
            return {f.name: getattr(self, f.name) for f in fields(self)}
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "support" or f.name in _TEXT:
                out[f.name] = _objects([v])
            else:
                out[f.name] = np.asarray(v)[None]
        return out

    # --- derived figures ----------------------------------------------------------------
    @property
    def ok(self):
        """True where the status is ``optimal`` (a bool for one case, an (N,) bool array for N cases)."""
        return self.status == "optimal"

    @property
    def support_mask(self) -> np.ndarray:
        """The support as a (…, 6) boolean mask."""
        if not self.shape:
            mask = np.zeros(N_MUSCLES, dtype=bool)
            mask[list(self.support)] = True
            return mask
        codes = np.fromiter((_CODES[s] for s in self.support.tolist()), dtype=int, count=len(self))
        return (codes[:, None] & _BITS) > 0

    @property
    def support_label(self):
        """Support as ``MR+SR+IR`` (empty string when no force); an (N,) array of labels for N cases."""
        if not self.shape:
            return _LABELS[self.support]
        return np.array([_LABELS[s] for s in self.support.tolist()], dtype=object)

    # --- tables ---------------------------------------------------------------------------
    def _table_columns(self) -> dict[str, list]:
        """The table columns a Solution fills (:data:`eomopt.tables.SOLVE`), in :meth:`row`'s order, as lists."""
        c = self._columns()
        support = c["support"].tolist()
        out = {"formulation": c["formulation"].tolist(), "solver": c["solver"].tolist(),
               "solver_version": c["solver_version"].tolist(), "status": c["status"].tolist()}
        for j, name in enumerate(MUSCLES):
            out[f"force_{name}_N"] = c["forces"][:, j].tolist()
        for j, axis in enumerate("xyz"):
            out[f"torque_{axis}_Nm"] = c["torque_achieved"][:, j].tolist()
        for j, axis in enumerate("xyz"):
            out[f"target_{axis}_Nm"] = c["torque_target"][:, j].tolist()
        out.update(
            residual_Nm=c["residual_Nm"].tolist(), residual_rel=c["residual_rel"].tolist(),
            bound_violation_N=c["bound_violation_N"].tolist(), support=[_LABELS[s] for s in support],
            support_size=[len(s) for s in support], objective=c["objective"].tolist(),
            certified=c["certified"].tolist(), optimality_gap=c["optimality_gap"].tolist(),
            certificate_gap_Nm=c["certificate_gap_Nm"].tolist(), build_time_s=c["build_time_s"].tolist(),
            solve_time_s=c["solve_time_s"].tolist(), solver_status=c["solver_status"].tolist(),
            message=c["message"].tolist(),
        )
        return out

    def row(self) -> dict:
        """Flat dict with unit-carrying keys, for tables and CSV (see :data:`eomopt.tables.SOLVE`); one case only."""
        if self.shape:
            raise TypeError(f"row() of a Solution of {len(self)} cases: use rows(), or sol[i].row()")
        return {k: v[0] for k, v in self._table_columns().items()}

    def rows(self) -> list[dict]:
        """One :meth:`row` per case (one case: a list of one)."""
        cols = self._table_columns()
        names = list(cols)
        return [dict(zip(names, values)) for values in zip(*cols.values())]

    def to_frame(self):
        """pandas DataFrame, one row per case, with exactly the columns and dtypes of :data:`eomopt.tables.SOLVE`.

        The columns of the case that a Solution does not carry (problem, motion, orientation,
        hill, muscles, load, tensions, activations, internal loading, problem source) are
        blank: '' / NaN / 0 / False (:meth:`eomopt.tables.Table.blank`); ``eomopt solve`` and the
        sweeps fill them (:mod:`eomopt.analysis.cases`).
        """
        import pandas as pd

        cols = self._table_columns()
        n = len(cols["status"])
        blank = SOLVE.blank()
        data = {c.name: pd.Series(cols[c.name] if c.name in cols else [blank[c.name]] * n, dtype=_PD_TYPES[c.dtype])
                for c in SOLVE.columns}
        return pd.DataFrame(data, columns=SOLVE.names)


#: Types a one-case field takes as they are.
_SCALARS = {object: (str,), float: (float,), bool: (bool,)}


def _per_case(name, value, shape, kind):
    """One field as a Python scalar (one case) or an (N,) array (N cases; a scalar is repeated)."""
    if not shape:
        if type(value) in _SCALARS[kind]:
            return value
        if np.ndim(value) != 0:
            raise ValueError(f"Solution: {name} of one case must be a scalar, got shape {np.shape(value)}")
        if kind is object:
            if not isinstance(value, str):
                raise ValueError(f"Solution: {name} must be a str, got {value!r}")
            return str(value)
        return kind(value)
    arr = np.asarray(value, dtype=kind)
    if arr.ndim == 0:
        if kind is object and not isinstance(value, str):
            raise ValueError(f"Solution: {name} must be a str, got {value!r}")
        full = np.empty(shape, dtype=kind)
        full[...] = arr.item()
        return full
    if arr.shape != shape:
        raise ValueError(f"Solution: {name} must have shape {shape} (one per case of forces), got {arr.shape}")
    if kind is object:
        bad = [i for i, v in enumerate(arr.tolist()) if not isinstance(v, str)]
        if bad:
            raise ValueError(f"Solution: {name} must be a str for every case, got {arr[bad[0]]!r} in case {bad[0]}")
    return arr.copy()


def _support(value, shape):
    """The support field: a tuple (one case) or an (N,) object array of tuples, from tuples or a bool mask."""
    if isinstance(value, np.ndarray) and value.dtype == bool:
        if value.shape != shape + (N_MUSCLES,):
            raise ValueError(f"Solution: a support mask must have shape {shape + (N_MUSCLES,)}, got {value.shape}")
        return _SUPPORTS[int(value @ _BITS)] if not shape else _supports_of_masks(value)
    if not shape:
        support = tuple(sorted({int(i) for i in value}))
        if any(not 0 <= i < N_MUSCLES for i in support):
            raise ValueError(f"Solution: support holds muscle indices 0..{N_MUSCLES - 1}, got {support}")
        return support
    if isinstance(value, np.ndarray) and value.dtype == object and value.shape == shape \
            and all(type(s) is tuple and s in _CODES for s in value.tolist()):
        return value.copy()  # canonical tuples per case, as this class stores them
    if len(value) != shape[0]:
        raise ValueError(f"Solution: support must have one entry per case ({shape[0]}), got {len(value)}")
    return _objects([_support(s, ()) for s in value])


def _empty() -> Solution:
    """A Solution of no case."""
    none = np.empty((0, 3))
    return Solution(formulation="", solver="", solver_version="", status="optimal", forces=np.empty((0, N_MUSCLES)),
                    torque_target=none, torque_achieved=none, residual_Nm=0.0, bound_violation_N=0.0, objective=0.0,
                    support=np.empty((0, N_MUSCLES), dtype=bool))


# --- recomputed checks ----------------------------------------------------------------
@dataclass(frozen=True)
class ProblemArrays:
    """The arrays of N ForceProblems that the checks read, stacked once per solve.

    Attributes:
        G: moment matrices (N, 3, 6), N·m per unit force; torque: T (N, 3), N·m;
        lower, upper: effective bounds (N, 6), N (0 for inactive muscles); force_scale: (N,), N.
    """

    G: np.ndarray
    torque: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    force_scale: np.ndarray

    @classmethod
    def of(cls, problems) -> "ProblemArrays":
        """The arrays of a sequence of ForceProblems (one gather per field)."""
        problems = list(problems)
        n = len(problems)
        return cls(np.array([p.G for p in problems], dtype=float).reshape(n, 3, N_MUSCLES),
                   np.array([p.torque for p in problems], dtype=float).reshape(n, 3),
                   np.array([p.effective_lower for p in problems], dtype=float).reshape(n, N_MUSCLES),
                   np.array([p.effective_upper for p in problems], dtype=float).reshape(n, N_MUSCLES),
                   np.array([p.force_scale for p in problems], dtype=float).reshape(n))

    @classmethod
    def one(cls, problem) -> "ProblemArrays":
        """The arrays of one ForceProblem, as a batch of one (views, no copy)."""
        return cls(problem.G[None], np.asarray(problem.torque)[None], problem.effective_lower[None],
                   problem.effective_upper[None], np.array([problem.force_scale], dtype=float))

    def __len__(self) -> int:
        return self.G.shape[0]

    def take(self, index) -> "ProblemArrays":
        """The arrays of the cases ``index``."""
        return ProblemArrays(self.G[index], self.torque[index], self.lower[index], self.upper[index],
                             self.force_scale[index])


@dataclass(frozen=True)
class Feasibility:
    """The recomputed feasibility of forces F for a ForceProblem.

    Attributes:
        achieved: G F (N·m); residual_Nm: |G F − T|; residual_rel: see :class:`Solution`.
        violation_N: largest bound violation (N); violation_rel: over the force scale.
    """

    achieved: np.ndarray
    residual_Nm: float
    residual_rel: float
    violation_N: float
    violation_rel: float

    def torque_ok(self, rtol: float) -> bool:
        """|G F − T| within rtol (relative)."""
        return within_rtol(self.residual_rel, rtol)

    def bounds_ok(self, rtol: float) -> bool:
        """Bound violation within rtol of the force scale."""
        return within_rtol(self.violation_rel, rtol)


@dataclass(frozen=True)
class Feasibilities:
    """:class:`Feasibility` of N cases as arrays: achieved (N, 3), the others (N,)."""

    achieved: np.ndarray
    residual_Nm: np.ndarray
    residual_rel: np.ndarray
    violation_N: np.ndarray
    violation_rel: np.ndarray

    def __getitem__(self, i) -> Feasibility:
        return Feasibility(self.achieved[i], float(self.residual_Nm[i]), float(self.residual_rel[i]),
                           float(self.violation_N[i]), float(self.violation_rel[i]))


def feasibility_many(problems, forces) -> Feasibilities:
    """:func:`feasibility` of N cases and forces (N, 6) in one array pass (the same numbers, bit for bit:
    G F by stacked matmul, the norms by hypot, the violations over arrays).

    Args:
        problems: the cases' :class:`ProblemArrays` (stacked once by the caller), or a sequence of ForceProblems.
        forces: (N, 6) forces (N).
    """
    arrays = problems if isinstance(problems, ProblemArrays) else ProblemArrays.of(problems)
    n = len(arrays)
    F = np.asarray(forces, dtype=float).reshape(n, N_MUSCLES)
    if not n:
        empty = np.empty(0)
        return Feasibilities(np.empty((0, 3)), empty, empty, empty, empty)
    G, T = arrays.G, arrays.torque
    achieved = (G @ F[:, :, None])[:, :, 0]
    residual = np.hypot.reduce(achieved - T, axis=1)
    tnorm = np.hypot.reduce(T, axis=1)
    zero = tnorm == 0
    rel = residual / np.where(zero, 1.0, tnorm)  # every denominator is non-zero: no warning to silence
    if zero.any():  # T = 0: relative to the torque the forces could make
        made = (column_norms(G[zero])[:, None, :] @ np.abs(F[zero])[:, :, None])[:, 0, 0]
        r = residual[zero]
        rel[zero] = np.where(made > 0, r / np.where(made > 0, made, 1.0), np.where(r == 0, 0.0, np.inf))
    violation = np.maximum(np.maximum((arrays.lower - F).max(axis=1), (F - arrays.upper).max(axis=1)), 0.0)
    scale = np.maximum(np.abs(F).max(axis=1), arrays.force_scale)
    vrel = np.where(scale > 0, violation / np.where(scale > 0, scale, 1.0), np.where(violation == 0, 0.0, np.inf))
    return Feasibilities(achieved, residual, rel, violation, vrel)


def feasibility(problem, forces) -> Feasibility:
    """Recompute G F, the torque residual and the bound violation, all scale-invariant.

    Forces and torques within double precision cannot overflow here: |G F| is at most the
    torque the forces make, and the norms are taken with hypot.
    """
    return feasibility_many(ProblemArrays.one(problem), np.asarray(forces, dtype=float)[None])[0]


def failed_solution(problem, *, formulation: str, solver: str, solver_version: str, status: str,
                    solver_status: str = "", message: str = "", build_time_s: float = 0.0,
                    solve_time_s: float = 0.0, certificate=None) -> Solution:
    """The record of one solve without forces (NaN forces): infeasible, not_converged or error."""
    nan = np.full(N_MUSCLES, np.nan)
    return Solution(
        formulation=formulation, solver=solver, solver_version=solver_version, status=status, forces=nan,
        torque_target=problem.torque, torque_achieved=np.full(3, np.nan), residual_Nm=float("nan"),
        bound_violation_N=float("nan"), objective=float("nan"), support=(),
        certificate_gap_Nm=float("nan") if certificate is None else certificate.gap_Nm,
        certificate=None if certificate is None else certificate.y,
        build_time_s=build_time_s, solve_time_s=solve_time_s, solver_status=solver_status, message=message[:300],
    )
