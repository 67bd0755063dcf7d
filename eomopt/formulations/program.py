r"""The canonical program every formulation produces and every backend solves.

.. math::

    \min_x \; \tfrac12 \lVert R x - r \rVert^2 + q^\top x + c
    \quad\text{s.t.}\quad A x = b,\quad C x \le d,\quad \ell \le x \le u,
    \quad x_i \in \mathbb{Z} \text{ where integrality}_i .

The quadratic term is given by its factor R (P = RᵀR, so that cvxpy can keep the
problem DPP with R as a Parameter; qpsolvers and the closed forms use P = RᵀR and the
linear term q − Rᵀr). Bounds may be ±inf; a variable with ℓ_i = u_i is *fixed* (an inactive
muscle has ℓ_i = u_i = 0) and is removed by the :class:`~eomopt.solvers.reductions.DropFixed`
reduction before a backend sees the program.

A formulation writes its program in SI units (forces in N, torque rows in N·m; a
mixed-integer program adds one binary per muscle), and the
:class:`~eomopt.solvers.reductions.Scale` reduction makes it unit-free. Kinds:

* ``qp`` / ``lp``: convex, R ≠ 0 or R absent; no integer variable;
* ``miqp`` / ``milp``: the same with integer variables (and the rows C x ≤ d coupling them);
* ``closed-form``: min ½‖c x − r‖² s.t. A x = b with R = c I (c > 0) and no bound but
  fixed variables, solved by the formula x = A⁺ b + (I − A⁺A) r / c (the paper's Eq. 6
  and 9); the bounds of the force problem are checked afterwards, never enforced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from eomopt.errors import FormulationError

#: Program kinds.
KINDS = ("closed-form", "qp", "lp", "miqp", "milp")


def _matrix(name, value, cols) -> np.ndarray:
    if value is None:
        return np.zeros((0, cols))
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise FormulationError(f"program: {name} must have {cols} columns, got shape {arr.shape}")
    return arr


def _vector(name, value, n, fill=0.0) -> np.ndarray:
    if value is None:
        return np.full(n, fill)
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else np.asarray(value, dtype=float)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        raise FormulationError(f"program: {name} must have shape ({'n' if n is None else n},), got {arr.shape}")
    return arr


def max_abs(a) -> float:
    """max |a_i| as a Python float (0 for an empty array).

    Small arrays (the programs here have 3 to 36 entries per array) go through Python
    floats, which is about twice as fast as numpy's reduction at this size.
    """
    if a.size <= 24:
        return max(map(abs, a.ravel().tolist()), default=0.0)
    return float(np.abs(a).max())


_NO_INTEGERS: dict[int, np.ndarray] = {}
_EMPTY_ROWS: dict[int, np.ndarray] = {}
_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


def _empty_rows(n: int) -> np.ndarray:
    """A shared read-only (0, n) matrix."""
    rows = _EMPTY_ROWS.get(n)
    if rows is None:
        rows = _EMPTY_ROWS[n] = np.zeros((0, n))
        rows.setflags(write=False)
    return rows


def _no_integers(n: int) -> np.ndarray:
    """A shared read-only all-False integrality mask of length n."""
    mask = _NO_INTEGERS.get(n)
    if mask is None:
        mask = _NO_INTEGERS[n] = np.zeros(n, dtype=bool)
        mask.setflags(write=False)
    return mask


@dataclass(frozen=True, eq=False)
class Program:
    """A validated instance of the canonical program (see the module docstring).

    Its arrays are not copied; treat them as immutable.

    Args:
        q: linear term, shape (n,).
        A, b: equality rows A x = b, shapes (m, n) and (m,).
        lower, upper: bounds, shape (n,); ±inf allowed, lower <= upper.
        R, r: factor of the quadratic term ½‖R x − r‖², shapes (k, n) and (k,); k = 0 for none.
        C, d: inequality rows C x <= d, shapes (p, n) and (p,).
        integrality: True where x_i must be an integer, shape (n,).
        constant: the constant c.
        kind: one of :data:`KINDS`.
        labels: a name per variable (``F_LR``, ``z_LR``), for messages.
    """

    q: np.ndarray
    A: np.ndarray = None
    b: np.ndarray = None
    lower: np.ndarray = None
    upper: np.ndarray = None
    R: np.ndarray = None
    r: np.ndarray = None
    C: np.ndarray = None
    d: np.ndarray = None
    integrality: np.ndarray = None
    constant: float = 0.0
    kind: str = "qp"
    labels: tuple[str, ...] = field(default=())

    def __post_init__(self):
        q = _vector("q", self.q, None)
        n = q.shape[0]
        A = _matrix("A", self.A, n)
        R = _matrix("R", self.R, n)
        C = _matrix("C", self.C, n)
        b = _vector("b", self.b, A.shape[0])
        r = _vector("r", self.r, R.shape[0])
        d = _vector("d", self.d, C.shape[0])
        lo = _vector("lower", self.lower, n, -np.inf)
        hi = _vector("upper", self.upper, n, np.inf)
        values = {"q": q, "A": A, "b": b, "R": R, "r": r, "C": C, "d": d, "lower": lo, "upper": hi}
        # One sum says "all finite" unless it overflows; only then is each array checked.
        total = sum(float(np.add.reduce(v, axis=None)) for v in (q, A, b, R, r, C, d) if v.size)
        if not math.isfinite(total):
            for name in ("q", "A", "b", "R", "r", "C", "d"):
                if not np.isfinite(values[name]).all():
                    raise FormulationError(f"program: {name} must be finite")
        if not ((lo <= hi).all() and float(np.maximum.reduce(lo, initial=-np.inf)) < np.inf
                and float(np.minimum.reduce(hi, initial=np.inf)) > -np.inf):  # NaN fails lo <= hi
            raise FormulationError("program: bounds must satisfy lower <= upper, lower < inf, upper > -inf")
        if self.integrality is None:
            integ, mixed_vars = _no_integers(n), False
        else:
            integ = np.asarray(self.integrality, dtype=bool)
            if integ.shape != (n,):
                raise FormulationError(f"program: integrality must have shape ({n},), got {integ.shape}")
            mixed_vars = bool(integ.any())
        if not math.isfinite(self.constant):
            raise FormulationError("program: the constant must be finite")
        if self.kind not in KINDS:
            raise FormulationError(f"program: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        mixed = self.kind in ("miqp", "milp")
        if mixed_vars != mixed:
            raise FormulationError(f"program: a {self.kind} program {'needs' if mixed else 'has no'} integer variables")
        if self.kind in ("lp", "milp") and R.shape[0]:
            raise FormulationError(f"program: a {self.kind} program has no quadratic term")
        if self.kind == "closed-form":
            free = lo < hi
            c = R[0, 0] if R.shape == (n, n) and n else 0.0
            if C.shape[0] or not c > 0 or not np.array_equal(R, c * np.eye(n)) \
                    or np.isfinite(lo[free]).any() or np.isfinite(hi[free]).any():
                raise FormulationError("program: a closed-form program is min ½‖c x − r‖² s.t. A x = b "
                                       "(R = c I with c > 0, no inequality, no bound but fixed variables)")
        labels = tuple(self.labels) if self.labels else tuple(f"x{i}" for i in range(n))
        if len(labels) != n:
            raise FormulationError(f"program: {n} variables need {n} labels, got {len(labels)}")
        values.update(integrality=integ, constant=float(self.constant), labels=labels)
        self.__dict__.update(values)

    @classmethod
    def assemble(cls, q, A=None, b=None, lower=None, upper=None, R=None, r=None, C=None, d=None,
                 integrality=None, constant=0.0, kind="qp", labels=(), separable=None) -> "Program":
        """A Program from float arrays of consistent shapes whose values are known to be valid,
        without the value checks of the constructor (finiteness, bound order).

        For the built-in formulations, whose data come from a validated ForceProblem and validated
        parameters (a test rebuilds each of their programs through the checking constructor). A
        formulation of your own should call ``Program(...)``. ``separable`` states what the
        formulation knows of its R (diagonal or not), instead of it being computed.
        """
        n = q.shape[0]
        empty = _empty_rows(n)
        A = empty if A is None else A
        R = empty if R is None else R
        C = empty if C is None else C
        program = cls.trusted(
            q=q, A=A, b=_EMPTY if b is None else b, R=R, r=np.zeros(R.shape[0]) if r is None else r,
            C=C, d=_EMPTY if d is None else d,
            lower=np.full(n, -np.inf) if lower is None else lower, upper=np.full(n, np.inf) if upper is None else upper,
            integrality=_no_integers(n) if integrality is None else integrality, constant=float(constant), kind=kind,
            labels=tuple(labels) if labels else tuple(f"x{i}" for i in range(n)),
        )
        if separable is not None:
            program.__dict__["_sep"] = bool(separable)
        return program

    @classmethod
    def trusted(cls, **fields) -> "Program":
        """A Program from fields that are valid by construction (every field given, arrays float, bools
        bool), without the checks: for reductions, which map valid programs to valid programs."""
        obj = object.__new__(cls)
        obj.__dict__.update(fields)
        return obj

    # --- sizes and structure ------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of variables."""
        return self.q.shape[0]

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return self.A.shape[0]

    @property
    def n_ineq(self) -> int:
        """Number of inequality rows."""
        return self.C.shape[0]

    # Derived arrays are cached in the instance dict by hand: functools.cached_property takes a
    # lock on every access in Python 3.11, which shows on a path solved a million times.
    @property
    def P(self) -> np.ndarray:
        """The quadratic matrix RᵀR, shape (n, n)."""
        P = self.__dict__.get("_P")
        if P is None:
            P = self.__dict__["_P"] = self.R.T @ self.R
        return P

    @property
    def q_total(self) -> np.ndarray:
        """The linear term of ½ xᵀPx + q_totalᵀx + const: q − Rᵀr."""
        qt = self.__dict__.get("_qt")
        if qt is None:
            qt = self.__dict__["_qt"] = self.q - self.R.T @ self.r if self.R.shape[0] else self.q
        return qt

    @property
    def separable(self) -> bool:
        """P is diagonal: every row of R has at most one non-zero (true for every formulation but nnls)."""
        sep = self.__dict__.get("_sep")
        if sep is None:
            sep = self.__dict__["_sep"] = bool(((self.R != 0).sum(axis=1) <= 1).all())
        return sep

    @property
    def lower_bounded(self) -> bool:
        """Some lower bound is finite."""
        return bool((self.lower > -np.inf).any())

    @property
    def upper_bounded(self) -> bool:
        """Some upper bound is finite."""
        ub = self.__dict__.get("_ub")
        if ub is None:
            ub = self.__dict__["_ub"] = bool((self.upper < np.inf).any())
        return ub

    @property
    def p_diagonal(self) -> np.ndarray:
        """diag(P) = column sums of R², shape (n,) (P itself when :attr:`separable`)."""
        p = self.__dict__.get("_pd")
        if p is None:
            p = self.__dict__["_pd"] = (self.R * self.R).sum(axis=0)
        return p

    @property
    def fixed(self) -> np.ndarray:
        """Variables with lower == upper."""
        return self.lower == self.upper

    def shape(self) -> "ProgramShape":
        """The structure of this program, what backends declare they can solve (a Program can be
        checked directly too: it has the same attributes)."""
        return ProgramShape(kind=self.kind, n=self.n, n_eq=self.n_eq, n_ineq=self.n_ineq, separable=self.separable,
                            lower_bounded=self.lower_bounded, upper_bounded=self.upper_bounded)

    # --- evaluation ---------------------------------------------------------------
    def objective(self, x) -> float:
        """½‖R x − r‖² + qᵀx + c at x."""
        x = np.asarray(x, dtype=float)
        val = float(self.q @ x) + self.constant
        if self.R.shape[0]:
            res = self.R @ x - self.r
            val += 0.5 * float(res @ res)
        return val

    def gradient(self, x) -> np.ndarray:
        """∇ of the objective at x: Rᵀ(R x − r) + q."""
        x = np.asarray(x, dtype=float)
        if self.R.shape[0]:
            return self.R.T @ (self.R @ x - self.r) + self.q
        return self.q.copy()


@dataclass(frozen=True)
class ProgramShape:
    """The structure of a program: what a backend's capability declaration is checked against.

    Attributes:
        kind: one of :data:`KINDS`.
        n: variables; n_eq: equality rows; n_ineq: inequality rows.
        separable: P is diagonal.
        lower_bounded, upper_bounded: some lower (upper) bound is finite.
    """

    kind: str
    n: int
    n_eq: int
    n_ineq: int = 0
    separable: bool = True
    lower_bounded: bool = True
    upper_bounded: bool = False
