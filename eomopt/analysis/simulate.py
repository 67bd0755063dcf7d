"""Dynamic simulation of an eye motion with geometry that follows the eye (issue 4).

The globe is a uniform solid sphere (docs/conventions.md §5), so with the angular velocity
ω (rad/s) in the orbit frame and no gyroscopic term

    I dω/dt = G(q) F(t) − T_load,     T_load = k_p θ + k_c |θ|² θ + k_v ω   (orbital load, optional)
    dq/dt   = ½ (ω, 0) ⊗ q                    (unit quaternion q, scipy order x, y, z, w)

with I = (2/5) M R² (kg·m²), θ the rotation vector of q relative to primary position (rad;
the orbital load pulls towards primary position whatever the start) and G(q) (N·m per unit F)
the moment matrix at the current orientation. The target follows a motion profile
(:mod:`eomopt.mechanics.saccade`) about a fixed unit axis a. By default (``profile=
"constant"``) it is the paper's trajectory (section IV): a constant angular acceleration α
(rad/s²),

    T_target(t) = I α a  [+ T_load with the orbital load]      (N·m),

either given as ``accel`` or as the angle φ reached from rest in the duration t_f:
α = 2 φ / t_f² (10° in 0.1 s by default, α ≈ 34.9 rad/s²). With ``profile="saccade"``
α becomes φ''(t) of a main-sequence saccade of amplitude ``angle_deg`` (its peak velocity
from the measured main sequence, its duration D from the profile's shape); the simulated
time defaults to D. The load (``load="orbital"``, or ``orbital_load=True``) is the
orbit's of :mod:`eomopt.mechanics.orbit`, with k_p, k_c, k_v from the model (a problem
file's ``[orbit]`` or an OpenSim model's orbital force) or UPAT's defaults.

At every evaluation of the right-hand side the forces F come from one
:class:`~eomopt.solvers.engine.ForceSolver`, built once per simulation and re-solved with
the step's G, T_target, Hill bounds and muscle set. Without Hill bounds the integrator's
stages re-use the previous step instead (``_Dynamics._warm``): the exact engine's ``nnls``
and ``l2`` start from the support of the last forces and keep it when the KKT conditions
hold to round-off (else the ForceSolver runs and gives the next support); every other
stage is a ForceSolver solve. Every history row is a ForceSolver solve, checked, its status
recorded; ``summary["warm_solves"]`` counts the warm stages. The warm stages solve the
formulation's own program on the support (nnls with its tie-break), so the trajectory is that of
a ForceSolver solve at every stage (measured: the final rotation vectors agree to 5e-16 of the
angle). The torque that moves the eye is the
delivered torque G F of the formulation's *own* forces, not T_target:

* a set that balances T_target (e.g. SR+MR+IR for adduction) delivers it exactly, so the
  eye turns about a by ½ α t² with no off-axis rotation, whatever the geometry does;
* a set that cannot balance it (SO+IR for depression) is best simulated with the
  ``nnls`` formulation: F minimises |G F − T_target| over F ≥ 0 (and the Hill bounds),
  and the residual r = G F − T_target is the torque the set leaves; it turns the eye
  off the motion axis (θ_off ≈ r t² / (2 I) while G changes little);
* an exact-torque formulation (``l2``, ``l1``, ...) is infeasible on such a set. By
  default (``fallback="nnls"``) that step takes the forces of a second, also built-once,
  ``nnls`` solver; the history records the formulation's status and ``forces_from``.
  With ``fallback=None`` the simulation stops with an :class:`InputError` instead;
* the closed forms (``pinv``, ``pinv-augmented``: the paper's Eq. 6 and 9) ignore F ≥ 0.
  Their forces are used as returned, negative ones included (the history's status then
  says ``bounds_violated``): that is what the paper's algorithm would make the eye do.

Integration: scipy ``solve_ivp`` (RK45 by default, ``rtol``/``atol``/``max_step``), or
with ``n_steps`` classical fixed-step RK4 on (q, ω), the quaternion renormalised after
each step (global error O(h⁴), measured in tests/test_simulate.py). With the default
tolerances (rtol = 1e-9, atol = 1e-12) the final angles are accurate to about 1e-9 rad
(≈ 1e-7 deg; measured 5e-12 rad for SO+IR depression) — below any figure the paper gives.

Stiffness: with the orbital load and a set that cannot balance the target, the velocity
normal to the torques the set can make is damped at the rate k_v / I ≈ 4.6e3 s⁻¹ for the
kim2020 globe (time constant 0.2 ms): RK45 then needs ~15 times more solves; ``method=
"Radau"`` gives the same result (to 1e-10 deg) with less than half of them.

With ``freeze_geometry=True`` the moment matrix and Hill bounds stay those of the start
orientation (a test device: the motion is then exactly ½ α t² for a balanced set, and
r t² / (2 I) off the axis for an unbalanced one); the lengths in the history still follow
the eye. Everything is in SI units; the history's column names carry their units.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from eomopt.errors import EomoptError, InputError
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import ForceProblem
from eomopt.mechanics.hill import ForceBounds, hill_bounds, optimal_lengths
from eomopt.mechanics.loading import InternalLoading, pull_directions, tensions, warn_if_exceeds_f0
from eomopt.mechanics.motions import DEFAULT_ANGLE_DEG, DEFAULT_DURATION_S, motion_axis
from eomopt.mechanics.orbit import OrbitalTissue, parse_load
from eomopt.mechanics.orientation import Orientation, as_orientation
from eomopt.mechanics.paths import batch_geometry, muscle_geometry
from eomopt.mechanics.saccade import PROFILES, MotionProfile, constant_profile, saccade_profile
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES, N_MUSCLES, parse_muscles, subset_label, subset_mask
from eomopt.model.source import problem_source
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import default_solver
from eomopt.tables import HISTORY, LOADING_COLUMNS, TENSION_COLUMNS

log = logging.getLogger(__name__)

#: Default integration tolerances of solve_ivp (relative, absolute on q and ω in rad/s).
DEFAULT_RTOL = 1e-9
DEFAULT_ATOL = 1e-12
#: Rows of the history written by the adaptive integrator (equally spaced, ends included).
DEFAULT_OUTPUT_POINTS = 101

_AXES = "xyz"
#: solve_ivp methods accepted by :func:`simulate`.
_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: Most fixed RK4 steps (and output points, and duration / max_step) a simulation accepts:
#: each step costs four solves (about 10 ms with Clarabel), so 100 000 steps already take
#: some 15 minutes; more is almost surely a typo, refused before any work.
MAX_STEPS = 100_000
#: Most right-hand-side evaluations (each one force solve) the adaptive integrator may spend:
#: the work of MAX_STEPS fixed RK4 steps. A run that needs more (a tolerance too tight for a
#: stiff case) is stopped there with an InputError instead of running on for hours.
MAX_RHS_EVALUATIONS = 4 * MAX_STEPS
#: Angles a simulation may reach about its axis (deg): above zero's round-off, at most one turn.
ANGLE_RANGE_DEG = (1e-6, 360.0)
#: Simulated durations accepted (s): from a microsecond to ten seconds (eye movements last
#: well under a second; longer is a typo, and 1e308 s overflows the acceleration).
DURATION_RANGE_S = (1e-6, 10.0)
#: Seconds before a simulation shows progress (shorter runs stay silent).
PROGRESS_DELAY_S = 2.0

#: Formulations whose integrator stages re-use the previous step's support (exact engine, no Hill bounds).
WARM_FORMULATIONS = ("nnls", "l2")
#: Round-off allowed in the warm start's KKT check, relative to max |G| · |T| (and |T| for l2's torque).
WARM_RTOL = 1e-12

#: Columns of :attr:`SimulationResult.history`, declared in :data:`eomopt.tables.HISTORY`.
HISTORY_COLUMNS: list[str] = HISTORY.names


def case_label(problem: str, motion: str | None, muscles: str, formulation: str) -> str:
    """File-name-safe label of a simulation: ``problem-motion-muscles-formulation``.

    Args:
        problem: the model's name.
        motion: the motion's name (``None`` or ``"torque"`` for a torque axis).
        muscles: ``"all"`` or the set's label (``IR+SO``).
        formulation: the formulation's name.
    """
    text = f"{problem}-{motion or 'torque'}-{muscles}-{formulation}"
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text)


def planned_label(model: EyeModel, *, motion=None, muscles=None, formulation="l2") -> str:
    """The label :func:`simulate` will give a run with these arguments (before running it), to
    check output paths before any work."""
    subset = parse_muscles(muscles)
    label = "all" if subset is None else subset_label(subset)
    return case_label(model.name, None if motion is None else str(motion).strip().lower(), label,
                      get_formulation(formulation).name)


def output_names(label: str) -> dict[str, str]:
    """File names in the output folder: ``{"csv": ..., "png": ..., "summary": ...}``."""
    return {"csv": f"{label}.csv", "png": f"{label}.png", "summary": f"{label}-summary.json"}


@dataclass(frozen=True)
class SimulationResult:
    """Time history and summary of one simulated motion.

    Attributes:
        history: one row per output time, columns :data:`HISTORY_COLUMNS` (SI, units in names).
        summary: final angle about the motion axis (deg), off-axis rotation (deg, per axis
            and its norm), settings, solver counts and timing; see :func:`simulate`.
        active: muscles allowed to pull, bool (6,).
    """

    history: pd.DataFrame
    summary: dict
    active: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES, dtype=bool))
    #: the integrator's states at the history's times, (rows, 7): q (x, y, z, w) and ω (rad/s)
    states: np.ndarray | None = field(default=None, repr=False, compare=False)
    #: what the trajectory depends on besides the model (see ``trajectory_of`` of :func:`simulate`)
    settings: tuple = field(default=(), repr=False, compare=False)

    @property
    def label(self) -> str:
        """File-name-safe label of the case, e.g. ``kim2020-depression-IR_SO-nnls``."""
        s = self.summary
        return case_label(s["problem"], s["motion"], s["muscles"], s["formulation"])

    def to_frame(self) -> pd.DataFrame:
        """The history (a copy): the CSV ``eomopt simulate --output`` writes, columns :data:`HISTORY_COLUMNS`."""
        return self.history[HISTORY_COLUMNS].copy()

    def write_csv(self, path, *, precision: int | None = None) -> Path:
        """Write the history to ``path`` (atomic; floats with ``precision`` significant digits, default 17)."""
        from eomopt.files import write_csv

        return write_csv(self.history, path, columns=HISTORY_COLUMNS, precision=precision)


# --------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------
def _positive_number(value, name: str, unit: str = "") -> float:
    what = f"{name} must be a positive number" + (f" of {unit}" if unit else "") + f", got {value!r}"
    if isinstance(value, bool):
        raise InputError(what)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(what) from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(what)
    return v


def _quat_rhs(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """dq/dt = ½ (ω, 0) ⊗ q for a scipy (x, y, z, w) quaternion and orbit-frame ω (rad/s)."""
    v, w = q[:3], q[3]
    dv = 0.5 * (w * omega + np.cross(omega, v))
    dw = -0.5 * float(omega @ v)
    return np.concatenate([dv, [dw]])


def rotation_sense(component: float, axis: str) -> str:
    """'counter-clockwise about x' for a positive component, 'clockwise about x' otherwise."""
    return f"{'counter-clockwise' if component > 0 else 'clockwise'} about {axis}"


def describe_rotation(vector_deg, *, threshold_deg: float = 1e-6) -> str:
    """Plain words for a small rotation vector in degrees, largest component first.

    Example: ``"0.636° clockwise about z, 0.285° counter-clockwise about y"``.
    """
    v = np.asarray(vector_deg, dtype=float)
    order = np.argsort(-np.abs(v))
    parts = [f"{abs(v[i]):.3g}° {rotation_sense(v[i], _AXES[i])}" for i in order if abs(v[i]) > threshold_deg]
    return ", ".join(parts) if parts else "none"


@dataclass
class _Step:
    """Everything evaluated at one state (SI units)."""

    G: np.ndarray
    lengths: np.ndarray
    tangent_points: np.ndarray
    forces: np.ndarray
    target: np.ndarray
    delivered: np.ndarray
    load: np.ndarray
    status: str
    forces_from: str


class _Dynamics:
    """The right-hand side of the simulation and its bookkeeping."""

    def __init__(self, model, *, axis, profile: MotionProfile, active, motion, formulation, solver, hill,
                 tissue: OrbitalTissue | None, start, freeze_geometry, fallback, force_solver=None):
        self.model = model
        self.axis = axis
        self.profile = profile
        self.accel = profile.accel
        self.active = active
        self.motion = motion
        self.inertia = model.inertia
        self.hill = hill
        self.tissue = tissue
        self.orbital = tissue is not None
        # built once, solved at every step (or handed in, to be re-used across simulations)
        # the exact engine by default where it takes the formulation (the same forces as Clarabel's to its
        # accuracy, certified, in microseconds); any solver when one is named
        self.solver = force_solver if force_solver is not None else \
            ForceSolver(formulation, solver or default_solver(formulation))
        self.formulation = self.solver.formulation
        self.fallback_name = fallback
        self._fallback = None
        self.f0 = model.f0 / model.tension_scale
        self.l_opt = optimal_lengths(model) if hill else None
        self.freeze = freeze_geometry
        self.frozen = None
        if freeze_geometry:
            geom = muscle_geometry(model, start)
            self.frozen = (geom.G, self._bounds(geom.lengths))
        self.n_solves = 0
        self.n_fallback = 0
        self.n_warm = 0
        self.statuses: dict[str, int] = {}
        # the integrator's stages re-use the support of the last forces (see _warm): the exact engine's nnls
        # and l2, without Hill bounds only
        self.warm = None
        if not hill and self.formulation.name in WARM_FORMULATIONS and self.solver.solver_name == "exact":
            self.warm = self.formulation.name
        self.support: np.ndarray | None = None

    def _bounds(self, lengths) -> ForceBounds:
        if not self.hill:
            return ForceBounds.unbounded()
        return hill_bounds(self.model, lengths=lengths, l_opt=self.l_opt)

    def target(self, t, rotvec, omega) -> tuple[np.ndarray, np.ndarray]:
        """(T_target, T_load) in N·m: I φ''(t) a + T_load with T_load = k_p θ + k_c |θ|² θ + k_v ω."""
        if self.orbital:
            load = self.tissue.elastic(rotvec) + self.tissue.viscosity * np.asarray(omega, dtype=float)
        else:
            load = np.zeros(3)
        accel = self.accel if self.profile.kind == "constant" else float(self.profile.acceleration(t))
        return self.inertia * accel * self.axis + load, load

    def _warm(self, G: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The forces of an integrator stage from the previous step, verified, or None (then the ForceSolver runs).

        * ``nnls`` (exact engine): min ‖G_S F_S − T‖² + ε g² ‖F_S‖² on the previous support S (the
          formulation's tie-break ε, g = max |G_ij| over the set), accepted when every F_S > 0 and
          no other muscle of the set could lower the objective (G_jᵀ (T − G F) ≤ 0 to round-off):
          the KKT conditions of the formulation's own program, so these are its optimal forces;
        * ``l2`` (exact engine): the minimum-norm forces on S, F_S = G_Sᵀ ν with G_S G_Sᵀ ν = T,
          accepted when F_S > 0 and G_jᵀ ν ≤ 0 for the other muscles of the set (KKT again).

        Only stages use it: every history row is solved by the ForceSolver (checked, its status
        recorded), and a stage the check refuses is too.
        """
        S = self.support
        if S is None or not S.any():
            return None
        GS = G[:, S]
        others = self.active & ~S
        g = float(np.max(np.abs(G[:, self.active])))
        scale = g * float(np.linalg.norm(target))
        if not scale > 0:
            return None
        if self.warm == "nnls":  # the formulation's tie-break ε g² ‖F‖² included: a unique minimiser on any S
            ridge = math.sqrt(self.formulation.tie_break) * g * np.eye(GS.shape[1])
            FS, _, rank, _ = np.linalg.lstsq(np.vstack([GS, ridge]), np.concatenate([target, np.zeros(GS.shape[1])]),
                                             rcond=None)
            if rank < GS.shape[1] or not np.all(FS > 0):
                return None
            gradient = G[:, others].T @ (target - GS @ FS)
        else:  # l2: minimum-norm forces on S that meet T exactly
            if GS.shape[1] < 3:
                return None
            try:
                nu = np.linalg.solve(GS @ GS.T, target)
            except np.linalg.LinAlgError:
                return None
            FS = GS.T @ nu
            if not np.all(FS > 0) or np.linalg.norm(GS @ FS - target) > WARM_RTOL * float(np.linalg.norm(target)):
                return None
            if np.any(G[:, others].T @ nu > WARM_RTOL * float(np.max(FS))):  # a muscle off S would pull
                return None
            gradient = np.zeros(0)
        if np.any(gradient > WARM_RTOL * scale):
            return None
        forces = np.zeros(N_MUSCLES)
        forces[S] = FS
        return forces

    def evaluate(self, t: float, y: np.ndarray, *, record: bool = False, geom=None) -> _Step:
        """Forces and torques at state y = (q, ω) (``geom``: its muscle geometry when already computed)."""
        q = y[:4] / np.linalg.norm(y[:4])
        omega = y[4:]
        rot = Rotation.from_quat(q)
        geom = muscle_geometry(self.model, rot) if geom is None else geom
        if self.freeze:
            G, bounds = self.frozen
        else:
            G, bounds = geom.G, self._bounds(geom.lengths)
        target, load = self.target(t, rot.as_rotvec(), omega)
        if self.warm is not None and not record:
            forces = self._warm(G, target)
            if forces is not None:
                self.n_solves += 1
                self.n_warm += 1
                return _Step(G, geom.lengths, geom.tangent_points, forces, target, G @ forces, load, "optimal",
                             self.formulation.name)
        problem = ForceProblem(
            G=G, torque=target, lower=bounds.lower, upper=bounds.upper, active=self.active,
            f0=self.f0, motion=self.motion, orientation=Orientation(rot),
            load="orbital" if self.orbital else "inertial", load_torque=load,
        )
        sol = self.solver.solve(problem)
        self.n_solves += 1
        status, source, forces = sol.status, self.formulation.name, sol.forces
        if not np.all(np.isfinite(forces)):
            if sol.status == "error" or self.fallback_name is None:
                label = subset_label(np.flatnonzero(self.active))
                hint = "" if sol.status == "error" else (
                    "; use formulation 'nnls' (least-squares delivered torque) or fallback='nnls'")
                raise InputError(
                    f"formulation {self.formulation.name} found no forces for muscle set {label} at "
                    f"t = {t:.6g} s: {sol.status} ({sol.message}){hint}"
                )
            if self._fallback is None:
                log.warning("%s is %s for muscle set %s at t = %.4g s: using %s forces (least-squares "
                            "delivered torque) wherever it finds none", self.formulation.name, sol.status,
                            subset_label(np.flatnonzero(self.active)), t, self.fallback_name)
                self._fallback = ForceSolver(self.fallback_name, default_solver(self.fallback_name))
            fb = self._fallback.solve(problem)
            self.n_fallback += 1
            if not np.all(np.isfinite(fb.forces)):
                raise EomoptError(f"fallback {self.fallback_name} found no forces either at t = {t:.6g} s: "
                                  f"{fb.status} ({fb.message})")
            forces, source = fb.forces, self.fallback_name
        if record:
            self.statuses[status] = self.statuses.get(status, 0) + 1
        if source == self.formulation.name and sol.ok:
            self.support = (forces > 0) & self.active  # the next stages start from it
        delivered = G @ forces
        return _Step(G, geom.lengths, geom.tangent_points, forces, target, delivered, load, status, source)

    def derivative(self, step: _Step, y: np.ndarray) -> np.ndarray:
        """d(q, ω)/dt from an evaluated step."""
        q = y[:4] / np.linalg.norm(y[:4])
        domega = (step.delivered - step.load) / self.inertia
        return np.concatenate([_quat_rhs(q, y[4:]), domega])

    def rhs(self, t, y):
        return self.derivative(self.evaluate(t, y), y)


# --------------------------------------------------------------------------------------
# integrators
# --------------------------------------------------------------------------------------
def _rk4(dyn: _Dynamics, y0: np.ndarray, duration: float, n_steps: int, progress=None):
    """Classical RK4 with n_steps fixed steps; returns times, states and the step records."""
    h = duration / n_steps
    ts = np.linspace(0.0, duration, n_steps + 1)
    ys = [y0]
    records = []
    y = y0
    for n in range(n_steps):
        t = ts[n]
        step = dyn.evaluate(t, y, record=True)  # k1, also the history row at t
        records.append(step)
        k1 = dyn.derivative(step, y)
        k2 = dyn.rhs(t + h / 2, y + h / 2 * k1)
        k3 = dyn.rhs(t + h / 2, y + h / 2 * k2)
        k4 = dyn.rhs(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        y[:4] /= np.linalg.norm(y[:4])
        ys.append(y)
        if progress is not None:
            progress.update(1)
    records.append(dyn.evaluate(ts[-1], y, record=True))
    return ts, np.array(ys), records, 4 * n_steps


class _WorkLimit(Exception):
    """Raised inside solve_ivp's right-hand side when MAX_RHS_EVALUATIONS is spent."""

    def __init__(self, t):
        super().__init__(t)
        self.t = float(t)


def _adaptive(dyn: _Dynamics, y0, duration, *, method, rtol, atol, max_step, output_points, progress=None):
    ts = np.linspace(0.0, duration, output_points)
    calls = 0

    def rhs(t, y):
        nonlocal calls
        calls += 1
        if calls > MAX_RHS_EVALUATIONS:  # solve_ivp has no work limit of its own
            raise _WorkLimit(t)
        if progress is not None:  # progress in simulated time (ms): the furthest time evaluated so far
            progress.set(1e3 * min(t, duration))
        return dyn.rhs(t, y)

    try:
        sol = solve_ivp(rhs, (0.0, duration), y0, method=method, t_eval=ts, rtol=rtol, atol=atol,
                        max_step=max_step)
    except _WorkLimit as stop:
        raise InputError(
            f"the adaptive integrator ({method}, rtol={rtol:g}) used {MAX_RHS_EVALUATIONS:,} force solves, its "
            f"limit, and reached t = {stop.t:.4g} of {duration:g} s; give a looser --rtol, a shorter motion or "
            "fixed --steps") from None
    if not sol.success:
        raise EomoptError(f"integration failed: {sol.message}")
    ys = sol.y.T.copy()
    ys[:, :4] /= np.linalg.norm(ys[:, :4], axis=1)[:, None]
    records = _records(dyn, ts, ys)
    return ts, ys, records, int(sol.nfev)


def _records(dyn: _Dynamics, ts, ys) -> list[_Step]:
    """The history rows: each state solved by the ForceSolver, the geometry of all of them in one call."""
    quats = np.stack([y[:4] / np.linalg.norm(y[:4]) for y in ys])  # as evaluate() normalises them
    geo = batch_geometry(dyn.model, Rotation.from_quat(quats))
    return [dyn.evaluate(t, y, record=True, geom=_RowGeometry(geo.G[k], geo.lengths[k], geo.tangent_points[k]))
            for k, (t, y) in enumerate(zip(ts, ys))]


@dataclass(frozen=True)
class _RowGeometry:
    """One orientation's part of a BatchGeometry, what evaluate() reads of a MuscleGeometry."""

    G: np.ndarray
    lengths: np.ndarray
    tangent_points: np.ndarray


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def _resolve_target(model, motion, torque_axis, angle_deg, accel, duration_s, profile="constant"):
    if motion is not None and torque_axis is not None:
        raise InputError("give a motion or a torque axis, not both")
    if motion is None and torque_axis is None:
        raise InputError("give a motion (e.g. 'adduction') or a torque axis (3 numbers)")
    if motion is not None:
        axis = motion_axis(motion)
        motion = str(motion).strip().lower()
    else:
        try:
            parts = torque_axis.split(",") if isinstance(torque_axis, str) else torque_axis
            axis = np.asarray([float(p) for p in parts], dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"torque axis must be 3 numbers X,Y,Z, got {torque_axis!r}") from None
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0:
            raise InputError(f"torque axis must be 3 finite numbers, not all zero, got {torque_axis!r}")
        axis = axis / np.linalg.norm(axis)
    if angle_deg is not None and accel is not None:
        raise InputError("give either a final angle or an angular acceleration, not both")
    kind = str(profile).strip().lower()
    if kind not in PROFILES:
        raise InputError(f"motion profile: expected one of {', '.join(PROFILES)}, got {profile!r}")
    if kind == "saccade":
        if accel is not None:
            raise InputError("a saccade's acceleration follows from its amplitude: give an angle, not an acceleration")
        amplitude = _positive_number(DEFAULT_ANGLE_DEG if angle_deg is None else angle_deg, "angle", "degrees")
        prof = saccade_profile(_in_range(amplitude, ANGLE_RANGE_DEG, "angle", "deg"))
        duration = prof.duration if duration_s is None else _in_range(
            _positive_number(duration_s, "duration", "seconds"), DURATION_RANGE_S, "duration", "s")
        return motion, axis, prof, duration
    duration = _in_range(_positive_number(DEFAULT_DURATION_S if duration_s is None else duration_s, "duration",
                                          "seconds"), DURATION_RANGE_S, "duration", "s")
    if accel is not None:
        alpha = _positive_number(accel, "angular acceleration", "rad/s²")
        # the angle it reaches, ½ α t_f², is bounded like a given angle (the work grows with it)
        reached = math.degrees(0.5 * alpha * duration * duration)
        low, high = ANGLE_RANGE_DEG
        if not low <= reached <= high:
            raise InputError(f"angular acceleration {alpha:g} rad/s² over {duration:g} s reaches {reached:.3g} deg; "
                             f"expected an angle from {low:g} to {high:g} deg (½ α t_f²)")
    else:
        angle = _positive_number(DEFAULT_ANGLE_DEG if angle_deg is None else angle_deg, "angle", "degrees")
        angle = _in_range(angle, ANGLE_RANGE_DEG, "angle", "deg")
        alpha = 2.0 * math.radians(angle) / duration**2
    return motion, axis, constant_profile(alpha, duration), duration


def _in_range(value: float, bounds, name: str, unit: str) -> float:
    """value if low <= value <= high, else an InputError stating the range."""
    low, high = bounds
    if not low <= value <= high:
        raise InputError(f"{name} must be from {low:g} to {high:g} {unit}, got {value:g} {unit}")
    return value


def _check_can_move(model, dyn: _Dynamics, start: Orientation, motion_label: str):
    """InputError when no muscle of the set has a moment along the start target torque."""
    G = dyn.frozen[0] if dyn.freeze else muscle_geometry(model, start).G
    # the largest acceleration of the profile (a saccade starts with none)
    target = dyn.inertia * dyn.accel * dyn.axis + (dyn.tissue.elastic(start.rotvec) if dyn.orbital else 0.0)
    along = G.T @ target  # N·m · N·m per unit F
    scale = np.max(np.abs(G)) * np.linalg.norm(target)
    if np.all(along[dyn.active] <= 1e-9 * scale):
        label = subset_label(np.flatnonzero(dyn.active))
        helpful = [MUSCLES[i] for i in range(N_MUSCLES) if along[i] > 1e-9 * scale]
        raise InputError(
            f"muscle set {label} cannot move the eye at all for {motion_label}: no muscle in it has a "
            f"moment along the target torque at the start orientation (G_i · T <= 0 for each), so the "
            f"best forces are zero; muscles that can: {', '.join(helpful) or 'none'}"
        )


def simulate(
    model: EyeModel | str,
    *,
    motion: str | None = None,
    torque_axis=None,
    angle_deg: float | None = None,
    accel: float | None = None,
    duration_s: float | None = None,
    formulation="l2",
    solver: str | None = None,
    muscles=None,
    hill: bool = False,
    orbital_load: bool = False,
    stiffness: float | None = None,
    viscosity: float | None = None,
    start=None,
    load: str | None = None,
    cubic: float | None = None,
    profile: str = "constant",
    max_step: float | None = None,
    n_steps: int | None = None,
    freeze_geometry: bool = False,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    method: str = "RK45",
    output_points: int = DEFAULT_OUTPUT_POINTS,
    fallback: str | None = "nnls",
    force_solver: ForceSolver | None = None,
    progress: bool | None = False,
    trajectory_of: SimulationResult | None = None,
) -> SimulationResult:
    """Simulate an eye motion from rest: constant acceleration or a saccade (see the module docstring).

    Args:
        model: an EyeModel, or a bundled problem name / problem file path.
        motion: primitive motion (``adduction``, ``depression``, ...), exclusive with ``torque_axis``.
        torque_axis: any axis (3 numbers or ``"X,Y,Z"``), normalised to a unit vector.
        angle_deg: angle φ (deg) reached about the axis from rest in ``duration_s``; α = 2φ/t_f².
            Default 10° when ``accel`` is not given.
        accel: angular acceleration α (rad/s²), exclusive with ``angle_deg``.
        duration_s: simulated time t_f (s), default 0.1 s (``saccade``: its duration D).
        formulation: any core formulation name (default ``l2``).
        solver: solver name; default ``exact`` where the exact engine takes the formulation
            (:func:`eomopt.solvers.registry.default_solver`), else the formulation's default.
        muscles: muscle set allowed to pull (``"SO,IR"``, names or indices), default all six.
        hill: Hill force bounds at every step (from the current path lengths).
        orbital_load: the muscles must also overcome T_load = k_p θ + k_c |θ|² θ + k_v ω (the same as
            ``load="orbital"``).
        stiffness: k_p (N·m/rad), used with ``orbital_load``; default the model's
            ``orbital_stiffness`` (e.g. read from an OpenSim model), else
            UPAT's (:data:`eomopt.mechanics.orbit.DEFAULT_STIFFNESS_NM_PER_RAD`).
        viscosity: k_v (N·m·s/rad), used with ``orbital_load``; default the model's
            ``orbital_damping``, else UPAT's (:data:`eomopt.mechanics.orbit.DEFAULT_VISCOSITY_NMS_PER_RAD`).
        start: start orientation (Orientation, Rotation or Fick angles in deg), default primary.
        load: ``inertial`` (default: the motion alone) or ``orbital`` (the motion against the orbit's
            tissues, :mod:`eomopt.mechanics.orbit`); ``hold`` (static fixation) is not a motion and is refused.
        cubic: k_c (N·m/rad³) of the orbital load; default the model's ``orbital_cubic_stiffness``, else
            UPAT's (:data:`eomopt.mechanics.orbit.DEFAULT_CUBIC_NM_PER_RAD3`).
        profile: ``constant`` (default, the paper's) or ``saccade`` (a main-sequence saccade of amplitude
            ``angle_deg``, :mod:`eomopt.mechanics.saccade`).
        max_step: largest step of the adaptive integrator (s).
        n_steps: use fixed-step RK4 with this many steps instead of solve_ivp.
        freeze_geometry: keep G and the Hill bounds of the start orientation.
        rtol, atol: tolerances of solve_ivp (ignored with ``n_steps``).
        method: solve_ivp method (``RK45``, ``DOP853``, ...).
        output_points: rows of the history with solve_ivp (with ``n_steps``: n_steps + 1 rows).
        fallback: formulation used at a step where ``formulation`` finds no forces
            (``None``: raise InputError there).
        force_solver: an already built ForceSolver to re-use (e.g. one per sweep worker);
            its formulation and solver replace ``formulation`` and ``solver``.
        progress: ``False`` (default): none; ``True`` or ``None``: after 2 s, a bar on a
            terminal or in a notebook, log lines otherwise (:class:`eomopt.progress.Progress`),
            in steps (``n_steps``) or in simulated milliseconds, with an estimate of the time left.
        trajectory_of: the result of the same simulation (same settings) on a model that differs from
            this one only in muscles outside the set, which do not pull and so cannot change the motion
            (e.g. a pulley-sign variant of the paper's anatomy, :mod:`eomopt.paper.sensitivity`): its
            states are taken and only the history is evaluated on this model (geometry, forces,
            loading). Checked: the settings must be the same and every history row's forces the same
            bits, else the motion is integrated anew. The caller vouches for the models.

    Returns:
        SimulationResult. ``summary`` keys include ``final_angle_deg`` (about the motion
        axis, relative to the start), ``target_angle_deg`` (½ α t_f²), ``off_axis_deg``
        (norm of the rest of the rotation vector) and ``off_axis_{x,y,z}_deg`` (its signed
        components; positive = counter-clockwise about that axis), ``off_axis_words``,
        ``max_residual_Nm``, ``statuses``, ``fallback_solves``, ``solves`` and ``wall_time_s``.

    Raises:
        InputError: bad input (negative duration or step, more than :data:`MAX_STEPS`
            steps, a motion and an axis both given, a muscle set that cannot move the eye at
            all, ...).
    """
    t_wall = time.perf_counter()
    if isinstance(model, (str, Path)):
        from eomopt.model.problem_file import load_problem

        model = load_problem(model)
    if not isinstance(model, EyeModel):
        raise InputError(f"model must be an EyeModel or a problem name, got {type(model).__name__}")
    motion, axis, prof, duration = _resolve_target(model, motion, torque_axis, angle_deg, accel, duration_s,
                                                   profile)
    alpha = prof.accel
    if n_steps is not None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise InputError(f"number of steps must be a positive integer, got {n_steps!r}")
        if max_step is not None:
            raise InputError("give a maximal step (adaptive) or a number of fixed steps, not both")
        if n_steps > MAX_STEPS:
            raise InputError(f"{n_steps} fixed steps asked, at most {MAX_STEPS} are allowed ({4 * n_steps:.3g} "
                             f"solves would take hours); use fewer steps or the adaptive integrator")
    if max_step is not None:
        max_step = _positive_number(max_step, "time step", "seconds")
        if duration / max_step > MAX_STEPS:
            raise InputError(f"max_step {max_step:g} s over {duration:g} s allows {duration / max_step:.3g} steps, "
                             f"more than {MAX_STEPS}; use a larger max_step")
    rtol = _positive_number(rtol, "rtol")
    atol = _positive_number(atol, "atol")
    if method not in _METHODS:
        raise InputError(f"unknown integration method {method!r}; expected one of {', '.join(_METHODS)}")
    if isinstance(output_points, bool) or not isinstance(output_points, (int, np.integer)) or \
            not 2 <= output_points <= MAX_STEPS + 1:
        raise InputError(f"output_points must be an integer from 2 to {MAX_STEPS + 1}, got {output_points!r}")
    subset = parse_muscles(muscles) if muscles is None or isinstance(muscles, str) or \
        all(isinstance(m, str) for m in muscles) else tuple(sorted(int(i) for i in muscles))
    active = subset_mask(subset)
    load = "orbital" if orbital_load and load is None else parse_load("inertial" if load is None else load)
    if orbital_load and load != "orbital":
        raise InputError(f"orbital_load=True contradicts load={load!r}")
    if load == "hold":
        raise InputError("load 'hold' is static fixation, not a motion: simulate 'inertial' or 'orbital' "
                         "(eomopt solve --load hold gives the fixation forces)")
    tissue = None
    gains = (0.0, 0.0, 0.0)
    if load == "orbital":
        base = OrbitalTissue.of(model)
        for name, value in (("stiffness", stiffness), ("viscosity", viscosity), ("cubic stiffness", cubic)):
            if value is not None and not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)
                                          and value >= 0):
                raise InputError(f"orbital {name} must be a finite number >= 0, got {value!r}")
        tissue = OrbitalTissue(base.stiffness if stiffness is None else stiffness,
                               base.cubic if cubic is None else cubic,
                               base.viscosity if viscosity is None else viscosity)
        gains = (tissue.stiffness, tissue.viscosity, tissue.cubic)
    start_o = as_orientation(start)
    get_formulation(formulation)  # unknown names fail here, before any work
    if fallback is not None:
        get_formulation(fallback)
    def dynamics():
        return _Dynamics(
            model, axis=axis, profile=prof, active=active, motion=motion, formulation=formulation, solver=solver,
            hill=hill, tissue=tissue, start=start_o, freeze_geometry=freeze_geometry, fallback=fallback,
            force_solver=force_solver,
        )

    dyn = dynamics()
    motion_label = motion or f"torque axis ({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g})"
    _check_can_move(model, dyn, start_o, motion_label)
    if n_steps is not None:
        integrator = f"RK4, {int(n_steps)} fixed steps"
    else:
        integrator = f"solve_ivp {method}, rtol={rtol:g}, atol={atol:g}" + (
            f", max_step={max_step:g} s" if max_step is not None else "")
    settings = (motion, tuple(axis.tolist()), tuple(active.tolist()), dyn.formulation.name, dyn.solver.solver_name,
                bool(hill), load, gains, (prof.kind, prof.accel, prof.duration), duration,
                tuple(start_o.rotation.as_quat().tolist()), bool(freeze_geometry), integrator, int(output_points),
                fallback)

    replayed = _replay(dyn, trajectory_of, settings) if trajectory_of is not None else None
    if replayed is not None:
        ts, ys, records = replayed
        n_rhs = int(trajectory_of.summary["rhs_evaluations"])
    else:
        if trajectory_of is not None:  # its rows' forces differ here: integrate (fresh counters)
            dyn = dynamics()
        y0 = np.concatenate([start_o.rotation.as_quat(), np.zeros(3)])
        from eomopt.progress import Progress

        total, unit = (int(n_steps), "steps") if n_steps is not None else (1e3 * duration, "simulated ms")
        with Progress(total, desc=f"simulate {motion or 'torque'}", unit=unit, enabled=progress is not False,
                      delay_s=PROGRESS_DELAY_S) as bar:
            if n_steps is not None:
                ts, ys, records, n_rhs = _rk4(dyn, y0, duration, int(n_steps), progress=bar)
            else:
                ts, ys, records, n_rhs = _adaptive(dyn, y0, duration, method=method, rtol=rtol, atol=atol,
                                                   max_step=np.inf if max_step is None else max_step,
                                                   output_points=int(output_points), progress=bar)

    history = _history(ts, ys, records, axis, start_o, model, load)
    if history["exceeds_f0"].any():
        first = int(np.argmax(history["exceeds_f0"].to_numpy()))
        warn_if_exceeds_f0(_loading(model, records[first]), f"{model.name} simulation at t = {ts[first]:.4g} s")
    final_rel = (Rotation.from_quat(ys[-1, :4]) * start_o.rotation.inv()).as_rotvec()
    along = float(final_rel @ axis)
    off = final_rel - along * axis
    off_deg = np.degrees(off)
    residual = np.stack([r.delivered - r.target for r in records])
    yaw, pitch, roll = np.degrees(Rotation.from_quat(ys[-1, :4]).as_euler("ZXY"))
    summary = {
        "problem": model.name,
        "motion": motion or "torque",
        "axis": [float(a) for a in axis],
        "muscles": "all" if subset is None else subset_label(subset),
        "formulation": dyn.formulation.name,
        "solver": dyn.solver.solver_name,
        "hill": bool(hill),
        "orbital_load": load == "orbital",
        "load": load,
        "stiffness_Nm_per_rad": gains[0],
        "viscosity_Nms_per_rad": gains[1],
        "cubic_Nm_per_rad3": gains[2],
        "profile": prof.kind,
        "peak_velocity_deg_s": math.degrees(prof.peak_velocity),
        "motion_duration_s": prof.duration,
        "freeze_geometry": bool(freeze_geometry),
        "start_fick_deg": [float(a) for a in start_o.fick()],
        "duration_s": duration,
        "accel_rad_s2": alpha,
        "target_torque_Nm": model.inertia * alpha,
        "target_angle_deg": math.degrees(float(prof.angle(duration))),
        "final_angle_deg": math.degrees(along),
        "angle_error_deg": math.degrees(along - float(prof.angle(duration))),
        "off_axis_deg": float(np.linalg.norm(off_deg)),
        "off_axis_x_deg": float(off_deg[0]),
        "off_axis_y_deg": float(off_deg[1]),
        "off_axis_z_deg": float(off_deg[2]),
        "off_axis_words": describe_rotation(off_deg),
        "final_yaw_deg": float(yaw) + 0.0,
        "final_pitch_deg": float(pitch) + 0.0,
        "final_roll_deg": float(roll) + 0.0,
        "final_forces_N": {m: float(f) for m, f in zip(MUSCLES, records[-1].forces)},
        "max_residual_Nm": float(np.max(np.linalg.norm(residual, axis=1))),
        "mean_residual_Nm": [float(v) for v in residual.mean(axis=0)],
        "statuses": dict(dyn.statuses),
        "fallback_solves": dyn.n_fallback,
        "solves": dyn.n_solves,
        "warm_solves": dyn.n_warm,
        "rhs_evaluations": n_rhs,
        "integrator": integrator,
        "trajectory": "integrated" if replayed is None else
        f"taken from {trajectory_of.summary['problem']} (the same muscles pull)",
        "wall_time_s": time.perf_counter() - t_wall,
    }
    log.info("simulated %s with %s (%s): %.4f deg about the axis, off-axis %s, %d solves in %.2f s",
             summary["motion"], summary["muscles"], summary["formulation"], summary["final_angle_deg"],
             summary["off_axis_words"], dyn.n_solves, summary["wall_time_s"])
    return SimulationResult(history=history, summary=summary, active=active, states=ys, settings=settings)


def _replay(dyn: _Dynamics, source: SimulationResult, settings: tuple):
    """(times, states, records) of ``source``'s trajectory with this model's history rows, or None when the
    settings differ or a row's forces are not the same bits as the source's (see ``trajectory_of``)."""
    if source.states is None or source.settings != settings or not isinstance(source.states, np.ndarray):
        return None
    ts = source.history["t_s"].to_numpy()
    ys = source.states
    records = _records(dyn, ts, ys)
    forces = source.history[[f"force_{m}_N" for m in MUSCLES]].to_numpy()
    same = all(np.array_equal(r.forces, f) and r.status == st and r.forces_from == fr for r, f, st, fr in
               zip(records, forces, source.history["status"], source.history["forces_from"]))
    if not same:
        log.info("the trajectory of %s does not apply (its forces differ); integrating", source.summary["problem"])
        return None
    return ts, ys, records


def _loading(model, record: _Step) -> InternalLoading:
    """Internal loading of one step: the step's G (frozen or not) and the eye's actual tangent points."""
    forces = np.asarray(record.forces, dtype=float)
    directions = pull_directions(model, record.tangent_points)
    return InternalLoading(tensions(model, forces), directions, record.G * forces[None, :], model.f0)


def _history(ts, ys, records, axis, start: Orientation, model, load_name: str = "inertial") -> pd.DataFrame:
    """The history table (columns :data:`HISTORY_COLUMNS`)."""
    rots = Rotation.from_quat(ys[:, :4])
    fick = np.degrees(rots.as_euler("ZXY")) + 0.0
    rotvec = rots.as_rotvec()
    rel = (rots * start.rotation.inv()).as_rotvec()
    along = rel @ axis
    off_vec = np.degrees(rel - along[:, None] * axis[None, :])
    forces = np.stack([r.forces for r in records])
    lengths = np.stack([r.lengths for r in records])
    comps = np.stack([r.G * r.forces[None, :] for r in records])  # (n, 3 axes, 6 muscles)
    cols: dict[str, object] = {"t_s": ts}
    for k, name in enumerate(("yaw_deg", "pitch_deg", "roll_deg")):
        cols[name] = fick[:, k]
    for k, a in enumerate(_AXES):
        cols[f"rotvec_{a}_rad"] = rotvec[:, k]
    cols["axis_angle_deg"] = np.degrees(along)
    cols["off_axis_deg"] = np.linalg.norm(off_vec, axis=1)
    for k, a in enumerate(_AXES):
        cols[f"off_axis_{a}_deg"] = off_vec[:, k]
    for k, a in enumerate(_AXES):
        cols[f"omega_{a}_rad_s"] = ys[:, 4 + k]
    for i, m in enumerate(MUSCLES):
        cols[f"force_{m}_N"] = forces[:, i]
    loads = [_loading(model, r).row() for r in records]
    for c in TENSION_COLUMNS:
        cols[c] = [row[c] for row in loads]
    for i, m in enumerate(MUSCLES):
        for k, a in enumerate(_AXES):
            cols[f"torque_{m}_{a}_Nm"] = comps[:, k, i]
    for i, m in enumerate(MUSCLES):
        cols[f"length_{m}_m"] = lengths[:, i]
    for i, m in enumerate(MUSCLES):
        cols[f"dlength_{m}_m"] = lengths[:, i] - lengths[0, i]
    for key, attr in (("target", "target"), ("delivered", "delivered")):
        arr = np.stack([getattr(r, attr) for r in records])
        for k, a in enumerate(_AXES):
            cols[f"{key}_{a}_Nm"] = arr[:, k]
    res = np.stack([r.delivered - r.target for r in records])
    load = np.stack([r.load for r in records])
    for k, a in enumerate(_AXES):
        cols[f"residual_{a}_Nm"] = res[:, k]
    cols["load"] = load_name
    for k, a in enumerate(_AXES):
        cols[f"load_{a}_Nm"] = load[:, k]
    for c in LOADING_COLUMNS:
        cols[c] = [row[c] for row in loads]
    cols["status"] = [r.status for r in records]
    cols["forces_from"] = [r.forces_from for r in records]
    cols.update({k: [v] * len(ts) for k, v in problem_source(model).row().items()})
    frame = pd.DataFrame(cols)
    return frame[HISTORY_COLUMNS]
