"""One anatomy under one choice of the two unsigned pulley heights, and its cached computations.

Every claim is checked on an :class:`Anatomy`. The searches, the paper's Eq. 9 solutions
and the simulated cases are computed once, on first use, and shared by every claim, the
Markdown report and ``eomopt reproduce`` (which writes the simulation histories and
figures from the same results: each case is simulated once).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eomopt.analysis.search import SearchResult, search_subsets
from eomopt.analysis.simulate import SimulationResult
from eomopt.errors import InputError
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import DEFAULT_ANGLE_DEG
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES, parse_muscles
from eomopt.paper.amplitude import CASE, AmplitudeStudy, amplitude_study
from eomopt.paper.rules import TwoAxes
from eomopt.paper.simulation import as_case, simulate_case
from eomopt.solvers.engine import ForceSolver

#: The loads the paper's claims can be checked under (``hold`` has no motion).
PAPER_LOADS = ("inertial", "orbital")


@dataclass
class Anatomy:
    """A model and the computations the claims share (lazy, cached).

    Args:
        label: name shown in the report, e.g. ``kim2020`` or ``kim2020 (LR z +0.33)``.
        model: the eye model.
        base: name of the anatomy before any sign change (the problem's name).
        variant: ``as given`` or which pulley heights were negated (e.g. ``LR z flipped``).
        hill: apply the Hill bounds in the searches.
        load: what the muscles answer in the simulated cases: ``inertial`` (the paper's I θ'' alone) or
            ``orbital`` (also the orbit's elastic, cubic and viscous torque). The static claims are at
            primary position at rest, where the orbit's torque is zero, so the load changes the
            simulations only.
        amplitude_from: another Anatomy whose amplitude study this one shares (the sign
            variants share their base's: the SO+IR case involves neither LR nor MR).
        shared: simulations shared by anatomies that differ in some muscles only (the four sign
            variants of one problem, :func:`eomopt.paper.sensitivity.sign_variants`): a case whose
            set pulls with the same muscles on another anatomy of the group takes that simulation's
            trajectory, and only its history is evaluated on this anatomy (checked: the forces of
            every history row must be the same bits, see ``trajectory_of`` of
            :func:`eomopt.analysis.simulate.simulate`). ``None``: every case is integrated.
    """

    label: str
    model: EyeModel
    base: str = ""
    variant: str = "as given"
    hill: bool = False
    load: str = "inertial"
    amplitude_from: "Anatomy | None" = field(default=None, repr=False)
    shared: dict | None = field(default=None, repr=False)
    _amplitude: dict = field(default_factory=dict, repr=False)
    _searches: dict = field(default_factory=dict, repr=False)
    _eq9: dict = field(default_factory=dict, repr=False)
    _sims: dict = field(default_factory=dict, repr=False)
    _solvers: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.base = self.base or self.model.name
        if self.load not in PAPER_LOADS:
            raise InputError(f"the paper's claims take load {' or '.join(PAPER_LOADS)}, got {self.load!r} "
                             "(hold has no motion to check)")

    @property
    def as_given(self) -> bool:
        """True for the anatomy as its problem file gives it."""
        return self.variant == "as given"

    def pulley_z_mm(self, muscle: str) -> float:
        """Pulley height z of a muscle (mm)."""
        return float(self.model.muscles[MUSCLES.index(muscle)].pulley[2] * 1e3)

    @property
    def signs_label(self) -> str:
        """``LR z −0.33, MR z +0.14`` (mm)."""
        return ", ".join(f"{m} z {self.pulley_z_mm(m):+.2f}".replace("-", "−") for m in ("LR", "MR"))

    @property
    def G(self) -> np.ndarray:
        """Moment matrix at primary position (N·m per unit F)."""
        return self.search("elevation").G

    def search(self, motion: str) -> SearchResult:
        """The full subset search of a primitive motion at primary position (cached)."""
        if motion not in self._searches:
            self._searches[motion] = search_subsets(self.model, motion=motion, hill=self.hill)
        return self._searches[motion]

    def solver(self, formulation: str) -> ForceSolver:
        """One ForceSolver per formulation, built once."""
        if formulation not in self._solvers:
            self._solvers[formulation] = ForceSolver(formulation)
        return self._solvers[formulation]

    def eq9(self, motion: str, muscles=None):
        """The paper's Eq. 9 on Table 4's set (or on ``muscles``): (Solution, ForceProblem), cached."""
        key = (motion, None if muscles is None else str(muscles))
        if key not in self._eq9:
            problem = force_problem(self.model, motion=motion, muscles=muscles)
            self._eq9[key] = (self.solver("pinv-augmented").solve(problem), problem)
        return self._eq9[key]

    def simulation(self, case, formulation: str = "nnls", *, angle_deg: float = DEFAULT_ANGLE_DEG) -> SimulationResult:
        """A simulated paper case (see :mod:`eomopt.paper.simulation`), simulated once and cached."""
        key = (as_case(case).key, formulation, float(angle_deg))
        if key not in self._sims:
            form = TwoAxes() if formulation == TwoAxes.name else formulation
            source = self._same_motion(key, as_case(case).muscles)
            result = simulate_case(self.model, case, form, angle_deg=angle_deg, load=self.load, trajectory_of=source)
            self._sims[key] = result
            if self.shared is not None and result.summary.get("trajectory") == "integrated":
                self.shared.setdefault((key, self.load), []).append((self.model, result))
        return self._sims[key]

    def _same_motion(self, key, muscles) -> SimulationResult | None:
        """A simulation of the group (``shared``) on a model equal to this one in every field but the muscles
        outside the case's set, or None."""
        if self.shared is None:
            return None
        on = set(parse_muscles(muscles))
        for model, result in self.shared.get((key, self.load), ()):
            mixed = tuple(mine if i not in on else theirs
                          for i, (mine, theirs) in enumerate(zip(self.model.muscles, model.muscles)))
            if model.replace(muscles=mixed) == self.model:
                return result
        return None

    def amplitude(self, formulation: str = "nnls") -> AmplitudeStudy:
        """The SO+IR depression residual as a function of the amplitude under one force rule (``nnls`` or
        ``two-axes``; cached; see eomopt.paper.amplitude)."""
        if self.amplitude_from is not None:
            return self.amplitude_from.amplitude(formulation)
        if formulation not in self._amplitude:
            known = {DEFAULT_ANGLE_DEG: self.simulation(CASE, formulation)}
            form = TwoAxes() if formulation == TwoAxes.name else formulation
            self._amplitude[formulation] = amplitude_study(self.model, known=known, formulation=form, load=self.load)
        return self._amplitude[formulation]

    def simulations(self) -> dict:
        """Every simulation run so far: {(case key, formulation, angle_deg): SimulationResult}."""
        return dict(self._sims)
