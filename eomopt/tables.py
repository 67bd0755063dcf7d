"""Every table eomopt writes, declared once: columns, dtype, unit, meaning and key columns.

A :class:`Table` is an ordered tuple of :class:`Column` s and the names of its key
columns (unique per row; rows are sorted by them where a table is assembled from many
cases). Column names carry their units (``force_LR_N``, ``residual_Nm``, ``yaw_deg``);
the ``unit`` field repeats the unit for the reader and for the generated column
reference (:func:`markdown`, written to ``docs/tables.md``), where ``1`` means
dimensionless and an empty unit a label, count or flag.

The analyses build their rows from these declarations (:meth:`Table.blank`,
:meth:`Table.check_row`, :meth:`Table.frame`); the writers validate a frame against its
table before writing (:meth:`Table.validate`). This module sits at the bottom of the
layers (it imports only :mod:`eomopt.errors` and the muscle names of :mod:`eomopt.names`),
so that nothing in ``analysis/`` needs ``report/`` and the declarations depend on nothing above them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from eomopt.errors import EomoptError
from eomopt.names import MUSCLES

#: Column dtypes. An empty ``str`` and a NaN ``float`` mean "none".
DTYPES = ("str", "float", "int", "bool")
_AXES = "xyz"


@dataclass(frozen=True)
class Column:
    """One column of a table.

    Args:
        name: the column name; a physical quantity's name ends in its unit.
        dtype: ``str``, ``float``, ``int`` or ``bool``.
        unit: SI unit (``N``, ``N·m``, ``m``, ``deg``, ``s``, ``N^2``), ``1`` for a
            dimensionless number, empty for labels, counts and flags.
        doc: what the column holds.
    """

    name: str
    dtype: str
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"column name {self.name!r} is not an identifier")
        if self.dtype not in DTYPES:
            raise ValueError(f"column {self.name}: dtype must be one of {DTYPES}, got {self.dtype!r}")


def per_muscle(pattern: str, dtype: str, unit: str, doc: str) -> tuple[Column, ...]:
    """One column per muscle, ``pattern`` with ``{m}`` replaced by LR, MR, SR, IR, SO, IO."""
    return tuple(Column(pattern.format(m=m), dtype, unit, doc.format(m=m)) for m in MUSCLES)


def per_axis(pattern: str, dtype: str, unit: str, doc: str) -> tuple[Column, ...]:
    """One column per axis, ``pattern`` with ``{a}`` replaced by x, y, z."""
    return tuple(Column(pattern.format(a=a), dtype, unit, doc.format(a=a)) for a in _AXES)


@dataclass(frozen=True)
class Table:
    """An ordered set of columns with its key columns.

    Args:
        name: short name (``solve``, ``search``, ...).
        columns: the columns, in order; names unique.
        keys: names of the key columns (each one of ``columns``).
        doc: what one row is.
    """

    name: str
    columns: tuple[Column, ...]
    keys: tuple[str, ...] = ()
    doc: str = ""
    _by_name: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        names = [c.name for c in self.columns]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"table {self.name}: duplicate columns {dup}")
        unknown = [k for k in self.keys if k not in names]
        if unknown:
            raise ValueError(f"table {self.name}: key columns {unknown} are not columns")
        object.__setattr__(self, "_by_name", {c.name: c for c in self.columns})

    # --- the declaration ------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Column names, in order."""
        return [c.name for c in self.columns]

    @property
    def dtypes(self) -> dict[str, str]:
        """dtype of each column."""
        return {c.name: c.dtype for c in self.columns}

    def column(self, name: str) -> Column:
        """The column called ``name``."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"table {self.name} has no column {name!r}") from None

    def __contains__(self, name) -> bool:
        return name in self._by_name

    def derive(self, name: str, *, drop=(), keys=None, prefix=(), suffix=(), doc: str | None = None) -> "Table":
        """A new table: this one's columns without ``drop``, with ``prefix`` and ``suffix`` columns added.

        A column of ``prefix``/``suffix`` already present here replaces nothing: the
        existing one is kept (and ``prefix`` columns move to the front).
        """
        front = [c for c in prefix]
        taken = {c.name for c in front} | set(drop)
        middle = [c for c in self.columns if c.name not in taken]
        taken |= {c.name for c in middle}
        back = [c for c in suffix if c.name not in taken]
        return Table(name, tuple(front + middle + back), tuple(self.keys if keys is None else keys),
                     self.doc if doc is None else doc)

    # --- rows and frames ------------------------------------------------------------
    def blank(self) -> dict:
        """A row with every column empty: '' / NaN / 0 / False."""
        fill = {"str": "", "float": math.nan, "int": 0, "bool": False}
        return {c.name: fill[c.dtype] for c in self.columns}

    def check_row(self, row: dict, where: str = "") -> dict:
        """``row`` restricted to the table, values coerced to the dtypes; raise on a missing column or a bad type."""
        where = where or f"{self.name} row"
        missing = [c for c in self._by_name if c not in row]  # dict order = column order
        if missing:
            raise EomoptError(f"{where}: row misses columns {missing}")
        out = {}
        for c in self.columns:
            v = row[c.name]
            if hasattr(v, "item") and getattr(v, "shape", None) == ():  # numpy scalar
                v = v.item()
            if c.dtype == "str":
                ok = isinstance(v, str)
            elif c.dtype == "bool":
                ok = isinstance(v, bool)
            elif c.dtype == "int":
                ok = isinstance(v, int) and not isinstance(v, bool)
            else:
                ok = isinstance(v, (int, float)) and not isinstance(v, bool)
                v = float(v) if ok else v
            if not ok:
                raise EomoptError(f"{where}: column {c.name} expects {c.dtype}, got {v!r}")
            out[c.name] = v
        return out

    def frame(self, rows, *, check_keys: bool = True):
        """DataFrame of rows (checked with :meth:`check_row`) with the declared dtypes; keys unique."""
        import pandas as pd

        pd_types = {"str": object, "float": "float64", "int": "int64", "bool": "bool"}
        rows = list(rows)
        values = self._columns_checked(rows)
        if values is None:  # some value needs coercion or is wrong: row by row (check_row names it)
            rows = [self.check_row(r) for r in rows]
            values = {c.name: [r[c.name] for r in rows] for c in self.columns}
        data = {c.name: pd.Series(values[c.name], dtype=pd_types[c.dtype]) for c in self.columns}
        frame = pd.DataFrame(data, columns=self.names)
        if check_keys and self.keys and len(frame):
            dup = frame.duplicated(subset=list(self.keys), keep=False)
            if dup.any():
                raise EomoptError(f"{self.name} table: duplicate key rows, e.g. "
                                  f"{frame[dup].iloc[0][list(self.keys)].to_dict()}")
        return frame

    #: Types a column accepts as they are (check_row would leave them unchanged, up to int -> float).
    _EXACT_TYPES = {"str": {str}, "bool": {bool}, "int": {int}, "float": {float, int}}

    def _columns_checked(self, rows) -> dict | None:
        """The columns of ``rows`` when every value already has its column's type (what check_row
        would accept without coercion), checked column by column; None when some row needs
        check_row (a missing column, a numpy scalar, a wrong type)."""
        try:
            values = {c.name: [r[c.name] for r in rows] for c in self.columns}
        except (KeyError, TypeError):
            return None
        for c in self.columns:
            if not set(map(type, values[c.name])) <= self._EXACT_TYPES[c.dtype]:
                return None
        return values

    def validate(self, frame, *, what: str | None = None):
        """Raise unless ``frame`` has exactly these columns; return it with the columns in order."""
        have = list(frame.columns)
        missing = [c for c in self.names if c not in have]
        extra = [c for c in have if c not in self._by_name]
        if missing or extra:
            raise EomoptError(f"{what or self.name + ' table'} does not match its declaration: "
                              f"missing {missing}, unexpected {extra}")
        return frame[self.names]


# --- shared column groups -------------------------------------------------------------
ORIENTATION = (
    Column("yaw_deg", "float", "deg", "Fick yaw θ (about z, positive = adduction of the right eye)"),
    Column("pitch_deg", "float", "deg", "Fick pitch φ (about the rotated x, positive = elevation)"),
    Column("roll_deg", "float", "deg", "Fick roll ψ (about the rotated y, positive = extorsion)"),
)
PROBLEM = Column("problem", "str", "", "name of the anatomy (the problem file's [problem] name)")
MOTION = Column("motion", "str", "", "primitive motion, 'torque' for a torque vector, or 'hold' for static "
                                    "fixation (the hold load)")
HILL = Column("hill", "bool", "", "Hill-model force bounds on")
SUBSET = Column("muscles", "str", "", "muscle set allowed to pull ('all' or e.g. MR+SR+IR)")
STATUS = Column("status", "str", "", "outcome of the row (see the table's statuses)")
MESSAGE = Column("message", "str", "", "why the status is what it is")
FORCES = per_muscle("force_{m}_N", "float", "N",
                    "scaled force F of {m}, the variable of Eq. 5 (tension / λ in moment strength mode)")
TENSIONS = per_muscle("tension_{m}_N", "float", "N",
                      "physical tension of {m}: λ F in moment strength mode, F in capacity mode")
TARGET = per_axis("target_{a}_Nm", "float", "N·m", "target torque T, {a} component")
#: The load the target torque answers (eomopt.mechanics.orbit) and the orbit's part of it.
LOAD = (
    Column("load", "str", "", "load of the target torque: inertial (the motion alone, the paper's), orbital (the "
                              "motion against the orbit's tissues) or hold (static fixation)"),
    *per_axis("load_{a}_Nm", "float", "N·m", "the orbit's part of the target torque (k_p θ + k_c |θ|² θ "
              "[+ k_v ω]), {a} component; 0 for the inertial load"),
)
#: Activations under the Hill curves (eomopt.formulations.physiological).
ACTIVATIONS = per_muscle("activation_{m}", "float", "1",
                         "activation a of {m}: (tension − F0 f_PE) / (F0 f_L) under the Hill curves; NaN "
                         "without Hill bounds or for a muscle that is off or slack")
#: Internal loading of the globe (eomopt.mechanics.loading).
LOADING = (
    *per_axis("net_force_{a}_N", "float", "N",
              "net force Σ t_i u_i the muscles put on the globe (the orbit bears it), {a} component"),
    Column("net_force_N", "float", "N", "magnitude of the net force on the globe"),
    Column("tension_total_N", "float", "N", "total tension Σ t_i"),
    Column("cocontraction_torque", "float", "1",
           "1 − |Σ τ_i| / Σ |τ_i|: share of the muscle moments that cancel (0 = pure load sharing)"),
    Column("cocontraction_force", "float", "1",
           "1 − |Σ t_i u_i| / Σ t_i: share of the tensions that cancel in the net force"),
    Column("exceeds_f0", "bool", "", "some tension exceeds its muscle's F0 (a warning is logged; the status "
                                     "is unchanged)"),
)
#: Which problem file and bytes produced the row (eomopt.model.source).
SOURCE = (
    Column("problem_path", "str", "", "problem file (bundled ones relative to the package root); empty for a "
                                      "model changed in memory"),
    Column("problem_sha256", "str", "", "SHA-256 of the problem file's bytes (empty with problem_path)"),
)

#: Names of the shared groups, for code that indexes frames.
FORCE_COLUMNS = [c.name for c in FORCES]
TENSION_COLUMNS = [c.name for c in TENSIONS]
LOADING_COLUMNS = [c.name for c in LOADING]
SOURCE_COLUMNS = [c.name for c in SOURCE]
TARGET_COLUMNS = [c.name for c in TARGET]

# --- solve ----------------------------------------------------------------------------
SOLVE = Table(
    "solve",
    (
        PROBLEM, MOTION, *ORIENTATION, HILL, SUBSET,
        Column("formulation", "str", "", "formulation name (l2, l1, pinv, ...)"),
        Column("solver", "str", "", "solver name (clarabel, qpsolvers:daqp, numpy, ...)"),
        STATUS,
        *FORCES,
        *TENSIONS,
        *per_axis("torque_{a}_Nm", "float", "N·m", "delivered torque G F, {a} component"),
        *TARGET,
        *LOAD,
        *ACTIVATIONS,
        Column("residual_Nm", "float", "N·m", "|G F − T|, recomputed by eomopt"),
        Column("residual_rel", "float", "1", "|G F − T| / |T| (for T = 0: relative to Σ |g_i| |F_i|, 0 for F = 0)"),
        Column("bound_violation_N", "float", "N", "largest violation of the force bounds and of the muscle set"),
        Column("support", "str", "", "muscles with non-zero force (e.g. MR+SR+IR)"),
        Column("support_size", "int", "", "number of muscles in the support"),
        Column("objective", "float", "", "the formulation's objective, recomputed from F in SI units"),
        Column("certified", "bool", "", "optimality certified by eomopt's own duality gap (False for "
               "mixed-integer formulations: optimal by the solver's word)"),
        Column("optimality_gap", "float", "1", "(objective − eomopt's dual bound) / max(1, |objective|) in the "
               "solver's scaled units; NaN when not computed"),
        Column("certificate_gap_Nm", "float", "N·m", "infeasible rows: y·T − h(y) of the Farkas certificate, a "
               "proven lower bound on |G F − T|"),
        *LOADING,
        Column("build_time_s", "float", "s", "time to build the solver's problem (0 when re-used)"),
        Column("solve_time_s", "float", "s", "time inside the solver call"),
        Column("solver_version", "str", "", "version of the package that carries the solver"),
        Column("solver_status", "str", "", "the solver's own status string"),
        *SOURCE,
        MESSAGE,
    ),
    keys=("problem", "motion", "load", "yaw_deg", "pitch_deg", "roll_deg", "hill", "muscles", "formulation", "solver"),
    doc="one row per solved case (eomopt solve --output, sweep task solve)",
)

SOLVE_COLUMNS = SOLVE.names

# --- search ---------------------------------------------------------------------------
SEARCH = Table(
    "search",
    (
        PROBLEM, MOTION, *ORIENTATION, HILL, *TARGET, *LOAD,
        Column("muscles", "str", "", "the muscle set tested (e.g. MR+SR+IR)"),
        Column("size", "int", "", "number of muscles in the set"),
        Column("status", "str", "", "ok (settled), unproven (certificate failed its check) or error"),
        Column("balanced", "bool", "", "the set balances T inside its force box"),
        Column("minimal", "bool", "", "balanced and no proper subset balances"),
        Column("cost_l2", "float", "N^2", "sum of squared l2 forces (balanced sets)"),
        Column("cost_l1", "float", "N", "sum of l1 forces (balanced sets)"),
        Column("margin", "float", "1", "distance of T from the boundary of the set's reachable torques / |T|"),
        Column("margin_arms", "float", "1", "largest relative error of every moment column that the set tolerates"),
        Column("distance_rel", "float", "1", "the balance test's distance of T from what S can make: min over the force box of |G F − T| / |T|_2, with the 2-norm of the residual (exact engine: the nnls residual) or its ∞-norm (the LP path, engine = \"lp\")"),
        Column("residual_Nm", "float", "N·m", "|G F − T| of the row's forces"),
        *per_axis("residual_{a}_Nm", "float", "N·m", "G F − T, {a} component"),
        Column("offaxis_deg", "float", "deg", "off-axis rotation the residual causes over 0.1 s"),
        *per_axis("offaxis_{a}_deg", "float", "deg", "off-axis rotation about {a}"),
        *per_muscle("force_{m}_N", "float", "N", "scaled l2 force F of {m} (balanced sets) or nnls force (unbalanced)"),
        *per_muscle("force_l1_{m}_N", "float", "N", "scaled l1 force F of {m} (balanced sets)"),
        *per_axis("certificate_{a}", "float", "1", "unit certificate vector y, {a} component (unbalanced sets)"),
        Column("certificate_gap_Nm", "float", "N·m", "y·T − h_S(y), a proven lower bound on |G F − T|"),
        Column("certificate_ok", "bool", "", "the certificate passed its independent check"),
        Column("lp_solver", "str", "", "solver of the balance test"),
        Column("qp_solver", "str", "", "solver of the row's forces"),
        *SOURCE,
        MESSAGE,
    ),
    keys=("problem", "motion", "load", "yaw_deg", "pitch_deg", "roll_deg", "hill", "muscles"),
    doc="one row per (problem, motion, orientation, subset) (eomopt search --output)",
)

# --- simulation history ---------------------------------------------------------------
HISTORY = Table(
    "history",
    (
        Column("t_s", "float", "s", "time since the start"),
        *ORIENTATION,
        *per_axis("rotvec_{a}_rad", "float", "rad", "rotation vector of the orientation, {a} component"),
        Column("axis_angle_deg", "float", "deg", "rotation from the start about the motion axis"),
        Column("off_axis_deg", "float", "deg", "rotation from the start off the motion axis"),
        *per_axis("off_axis_{a}_deg", "float", "deg", "off-axis rotation about {a}"),
        *per_axis("omega_{a}_rad_s", "float", "rad/s", "angular velocity, {a} component"),
        *FORCES,
        *TENSIONS,
        *(c for m in MUSCLES for c in per_axis(f"torque_{m}_{{a}}_Nm", "float", "N·m",
                                               f"torque of {m}, {{a}} component")),
        *per_muscle("length_{m}_m", "float", "m", "path length of {m}"),
        *per_muscle("dlength_{m}_m", "float", "m", "change of the path length of {m} since the start"),
        *TARGET,
        *per_axis("delivered_{a}_Nm", "float", "N·m", "delivered torque G F, {a} component"),
        *per_axis("residual_{a}_Nm", "float", "N·m", "G F − T, {a} component"),
        *LOAD,
        *LOADING,
        Column("status", "str", "", "status of the step's force solve"),
        Column("forces_from", "str", "", "formulation whose forces moved the eye at this step"),
        *SOURCE,
    ),
    keys=("t_s",),
    doc="one row per output time of a simulation (eomopt simulate --output)",
)

# --- sweeps ---------------------------------------------------------------------------
SAMPLE = Column("sample", "int", "", "perturbed anatomy number (0 = the nominal anatomy)")
MAGNITUDE = Column("magnitude_Nm", "float", "N·m", "torque magnitude used")
SIGMA = Column("sigma_mm", "float", "mm", "standard deviation of the anatomical perturbation")
_FORM_SOLVER = (SOLVE.column("formulation"), SOLVE.column("solver"))

#: Key columns of a sweep case, in sort order, per task. Search rows add the subset
#: (``muscles``) after these; solve and simulate cases carry it as an axis.
SWEEP_KEYS: dict[str, tuple[Column, ...]] = {
    "solve": (PROBLEM, SAMPLE, MOTION, MAGNITUDE, LOAD[0], *ORIENTATION, HILL, SUBSET, *_FORM_SOLVER),
    "simulate": (PROBLEM, SAMPLE, MOTION, MAGNITUDE, LOAD[0], *ORIENTATION, HILL, SUBSET, *_FORM_SOLVER),
    "search": (PROBLEM, SAMPLE, MOTION, MAGNITUDE, LOAD[0], *ORIENTATION, HILL),
}
CASE_KEYS = {task: [c.name for c in cols] for task, cols in SWEEP_KEYS.items()}

#: Columns written to the timing sidecar only (they differ from run to run).
TIMING = (SOLVE.column("build_time_s"), SOLVE.column("solve_time_s"))
CASE_TIME = Column("case_time_s", "float", "s",
                   "wall time of the case in its worker: its chunk's wall time divided by the chunk's cases "
                   "(a chunk runs as one batch)")

SEARCH_SUMMARY = Table(
    "search-summary",
    (
        SIGMA, STATUS,
        Column("n_balanced", "int", "", "number of balanced sets"),
        Column("n_minimal", "int", "", "number of minimal balanced sets"),
        Column("minimal_sets", "str", "", "minimal sets by increasing l2 cost, joined by ';'"),
        Column("balanced_sets", "str", "", "every balanced set tested, joined by ';'"),
        Column("best_set", "str", "", "the cheapest minimal set (lowest l2 cost)"),
        Column("best_size", "int", "", "number of muscles in best_set"),
        Column("best_cost_l2", "float", "N^2", "l2 cost of best_set"),
        Column("best_cost_l1", "float", "N", "l1 cost of best_set"),
        Column("best_margin", "float", "1", "torque margin of best_set"),
        *per_muscle("force_{m}_N", "float", "N", "l2 scaled force F of {m} on best_set (tension / λ in moment "
                                                  "strength mode: not a physical force there)"),
        *per_muscle("tension_{m}_N", "float", "N", "physical tension of {m} on best_set, as in the solve table: "
                                                   "λ F in moment strength mode, F in capacity mode"),
        MESSAGE,
    ),
    doc="one row per search case (sweep task search with rows = 'summary'), after the case keys",
)

SIMULATE_SUMMARY = Table(
    "simulate-summary",
    (
        SIGMA,
        Column("status", "str", "", "ok, or fallback when some steps took the nnls forces"),
        Column("accel_rad_s2", "float", "rad/s^2", "target angular acceleration α"),
        Column("duration_s", "float", "s", "simulated time"),
        Column("target_angle_deg", "float", "deg", "½ α t² at the end"),
        Column("final_angle_deg", "float", "deg", "rotation about the motion axis at the end"),
        Column("angle_error_deg", "float", "deg", "final_angle_deg − target_angle_deg"),
        Column("off_axis_deg", "float", "deg", "off-axis rotation at the end"),
        *per_axis("off_axis_{a}_deg", "float", "deg", "off-axis rotation about {a} at the end"),
        Column("final_yaw_deg", "float", "deg", "Fick yaw at the end"),
        Column("final_pitch_deg", "float", "deg", "Fick pitch at the end"),
        Column("final_roll_deg", "float", "deg", "Fick roll at the end"),
        *per_muscle("force_{m}_N", "float", "N", "force of {m} at the end"),
        Column("max_residual_Nm", "float", "N·m", "largest |G F − T| over the steps"),
        Column("solves", "int", "", "number of force solves"),
        Column("fallback_solves", "int", "", "solves that took the nnls forces"),
        Column("step_statuses", "str", "", "status counts of the steps"),
        Column("off_axis_words", "str", "", "the off-axis rotation in words"),
        MESSAGE,
    ),
    doc="one row per simulated case (sweep task simulate), after the case keys",
)

# --- geometry -------------------------------------------------------------------------
MUSCLE = Column("muscle", "str", "", "muscle (LR, MR, SR, IR, SO, IO)")
_FICK_ARMS = (
    Column("moment_arm_yaw_m", "float", "m", "−∂l/∂yaw: moment about the yaw axis per unit tension"),
    Column("moment_arm_pitch_m", "float", "m", "−∂l/∂pitch: moment about the pitch axis per unit tension"),
    Column("moment_arm_roll_m", "float", "m", "−∂l/∂roll: moment about the roll axis per unit tension"),
)
LENGTH = Column("length_m", "float", "m", "path length origin → via points → pulley → (wrap →) insertion")

GEOMETRY = Table(
    "geometry",
    (
        PROBLEM, *ORIENTATION, MUSCLE, LENGTH, *_FICK_ARMS,
        *per_axis("arm_{a}_m", "float", "m", "moment of a unit tension about the world {a} axis (column of G / λ)"),
        Column("wrapping", "bool", "", "the path wraps over its sphere"),
        Column("wrap_radius_m", "float", "m", "radius of the wrap sphere"),
        *per_axis("tangent_{a}_m", "float", "m", "where the path leaves the globe towards the pulley, {a}"),
        *per_axis("arc_start_{a}_m", "float", "m", "where the path meets the sphere coming from the insertion, {a}"),
        *per_axis("direction_{a}", "float", "1", "unit direction of pull on the globe (towards the pulley), {a}"),
    ),
    keys=("problem", "yaw_deg", "pitch_deg", "roll_deg", "muscle"),
    doc="one row per muscle at one orientation (eomopt geometry --output FILE.csv)",
)

OPENSIM_REFERENCE = Table(
    "opensim-reference",
    (
        Column("model", "str", "", "bundled OpenSim model (upat-v1, upat-v4)"),
        Column("wrap", "str", "", "wrap object OpenSim used: ellipsoid (the published file) or sphere (WrapSphere)"),
        *ORIENTATION, MUSCLE, LENGTH, *_FICK_ARMS,
    ),
    keys=("model", "wrap", "yaw_deg", "pitch_deg", "roll_deg", "muscle"),
    doc="OpenSim's own lengths and moment arms (computeMomentArm) on the agreement grid "
        "(problems/opensim/reference/, written by tools/opensim_reference.py)",
)

OPENSIM_AGREEMENT = Table(
    "opensim-agreement",
    (
        Column("model", "str", "", "bundled OpenSim model (upat-v1, upat-v4)"),
        Column("wrap", "str", "", "wrap object OpenSim used: ellipsoid (the published file) or sphere (WrapSphere)"),
        MUSCLE,
        Column("orientations", "int", "", "number of orientations compared"),
        Column("max_length_diff_m", "float", "m",
               "largest |l_eomopt − l_OpenSim|, 2 significant digits (1e-12 stands for anything below)"),
        Column("max_moment_arm_diff_m", "float", "m",
               "largest |moment arm eomopt − OpenSim| over yaw, pitch, roll, 2 significant digits (1e-12: below)"),
        Column("opensim", "str", "", "OpenSim version, and live or stored reference"),
    ),
    keys=("model", "wrap", "muscle"),
    doc="worst differences between eomopt and OpenSim per model, wrap object and muscle "
        "(reports/opensim-agreement.csv)",
)


# --- the paper report (eomopt paper) -----------------------------------------------------------
_ANATOMY = (
    Column("anatomy", "str", "", "the anatomy (problem name)"),
    Column("variant", "str", "", "'as given', or which unsigned pulley heights were negated"),
    Column("LR_pulley_z_mm", "float", "mm", "LR pulley height in this variant"),
    Column("MR_pulley_z_mm", "float", "mm", "MR pulley height in this variant"),
)
PAPER_CLAIMS = Table(
    "paper-claims",
    (
        Column("claim", "str", "", "claim identifier"),
        Column("group", "str", "", "report section"),
        Column("text", "str", "", "the claim as the paper makes it"),
        Column("where", "str", "", "where the paper makes it"),
        *_ANATOMY,
        Column("verdict", "str", "", "holds, holds only partly, fails or not testable"),
        Column("marginal", "bool", "", "the verdict rests on a moment component below 5 % of the main one"),
        Column("counted", "bool", "", "the claim is the paper's own (False: a view it cites and rejects)"),
        Column("amplitude", "str", "", "how the claim depends on the assumed amplitude"),
        Column("short", "str", "", "the deciding numbers, briefly"),
        Column("detail", "str", "", "the numbers behind the verdict"),
        Column("rule", "str", "", "how the verdict is decided"),
    ),
    keys=("claim", "anatomy", "variant"),
    doc="one row per claim of the paper and anatomy variant (eomopt paper: paper-claims.csv)",
)
PAPER_SETS = Table(
    "paper-sets",
    (
        *_ANATOMY,
        Column("motion", "str", "", "primitive motion"),
        Column("minimal_sets", "str", "", "minimal balancing sets by increasing l2 cost, joined by ';'"),
        Column("gained", "str", "", "minimal sets this variant has and the anatomy as given has not"),
        Column("lost", "str", "", "minimal sets of the anatomy as given this variant has not"),
    ),
    keys=("anatomy", "variant", "motion"),
    doc="one row per anatomy variant and primitive motion (eomopt paper: paper-sets.csv)",
)
PAPER_LOADING = Table(
    "paper-loading",
    (
        Column("anatomy", "str", "", "the anatomy (problem name), as given"),
        Column("motion", "str", "", "primitive motion"),
        Column("set", "str", "", "muscle set"),
        Column("role", "str", "", "Table 4 (Eq. 9 tensions) or the cheapest minimal set (l2 tensions)"),
        Column("tension_total_N", "float", "N", "total tension Σ t_i"),
        *per_axis("net_force_{a}_N", "float", "N", "net force on the globe, {a} component"),
        Column("net_over_total", "float", "1", "|net force| / Σ t_i"),
        Column("tension_abs_total_N", "float", "N", "Σ |t_i| (differs from Σ t_i where a muscle must push)"),
        Column("net_over_abs_total", "float", "1", "|net force| / Σ |t_i|"),
        Column("cocontraction_torque", "float", "1", "1 − |Σ τ_i| / Σ |τ_i|"),
        Column("cocontraction_force", "float", "1", "1 − |Σ t_i u_i| / Σ t_i"),
        Column("stiffness_min_Nm_per_rad", "float", "N·m/rad", "smallest eigenvalue of the tension stiffness K"),
        Column("stiffness_max_Nm_per_rad", "float", "N·m/rad", "largest eigenvalue of K"),
        Column("margin", "float", "1", "torque margin of the set (NaN: it does not balance)"),
        Column("negative", "bool", "", "some tension is negative (the set needs a muscle to push)"),
    ),
    keys=("anatomy", "motion", "role"),
    doc="internal loading of Table 4's set and of the cheapest minimal set per motion (eomopt paper: "
        "paper-loading.csv), 10° in 0.1 s",
)

#: Every table, for the generated column reference.
TABLES = (SOLVE, SEARCH, HISTORY, SEARCH_SUMMARY, SIMULATE_SUMMARY, GEOMETRY, OPENSIM_REFERENCE,
          OPENSIM_AGREEMENT, PAPER_CLAIMS, PAPER_SETS, PAPER_LOADING)


def markdown() -> str:
    """The column reference of every table (written to ``docs/tables.md``)."""
    lines = ["# Tables eomopt writes", "",
             "Generated from `eomopt/tables.py` by `python -m eomopt.tables`; do not edit by hand.",
             "Units: `1` = dimensionless; an empty unit is a label, a count or a flag.", ""]
    for table in TABLES:
        lines += [f"## {table.name}", "", table.doc[:1].upper() + table.doc[1:] + ".", ""]
        if table.keys:
            lines += ["Key columns: " + ", ".join(f"`{k}`" for k in table.keys) + ".", ""]
        lines += ["| column | dtype | unit | meaning |", "|---|---|---|---|"]
        lines += [f"| `{c.name}` | {c.dtype} | {c.unit} | {c.doc} |" for c in table.columns]
        lines.append("")
    sweep = ["## sweep", "",
             "A sweep's table is its task's key columns, then the task's columns (sweep tables drop the "
             "timings, which go to `FILE.timing.csv` with the key columns and `case_time_s`).", ""]
    for task, cols in SWEEP_KEYS.items():
        sweep.append(f"- {task}: " + ", ".join(f"`{c.name}`" for c in cols))
    return "\n".join(lines + sweep) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(markdown(), end="")
