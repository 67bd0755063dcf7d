"""The ``lp`` engine of the muscle-set search: a HiGHS balance LP and ForceSolvers per subset.

The definitions are in :mod:`eomopt.analysis.search`. This is the general path: one
block LP (all 63 balance LPs at once, :class:`~eomopt.analysis.balance.BlockBalanceLP`),
then l2 and l1 forces of balanced sets and nnls forces of unbalanced ones through
:class:`~eomopt.solvers.engine.ForceSolver` (DAQP, then PIQP, then Clarabel), about
80 ms per target. The ForceSolvers work in column-normalised variables x_i = ‖g_i‖ F_i
(:func:`normalised`: the same objective of the same forces, on data that do not depend
on a muscle's strength, so that a column scaled by 1e9 or 1e-12 is solved as well as the
others; l1 there only when its SI solve fails, see :meth:`LPSearch._force`); their forces
are unscaled and checked again in the original units by the solvers' one checker
(:func:`unscaled`). The exact engine (:mod:`eomopt.analysis.search_exact`) is the default;
this path is the explicit alternative and its fallback for targets it cannot settle.

Its answers are judged by ForceSolver's checks (to ForceSolver's rtol) and
:func:`~eomopt.analysis.balance.verify_certificate`, not by the exact engine's re-check
(:func:`eomopt.analysis.search_exact.search_many`): that one's tolerances are the kernel's
(bounds to 1e-9 of the row's largest force, l1 forces within rtol of T), which the QP
solvers' answers do not meet although ForceSolver certifies them (DAQP's nnls F_SO =
−2e-19 where the answer is F = 0; l1 forces 9.4e-9 |T| from T with rtol 1e-9): run on the
LP path's rows it turned 33 of the 378 rows of ``eomopt search --method lp`` into errors.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from eomopt.analysis.balance import (
    DEFAULT_LP_SOLVER,
    BalanceLP,
    BlockBalanceLP,
    arm_margin,
    balance_margin,
    offaxis_rotation,
    verify_certificate,
)
from eomopt.analysis.search_results import (
    DEFAULT_QP_SOLVERS,
    INDEX,
    SearchResult,
    SubsetResult,
    empty_arrays,
    patch,
    proper_subsets,
    safe_norm,
    tested_mask,
)
from eomopt.checks import tilt
from eomopt.errors import InputError
from eomopt.formulations import get_formulation
from eomopt.model.muscles import subset_label, subset_mask
from eomopt.solvers.assess import assess
from eomopt.solvers.result import feasibility

logger = logging.getLogger(__name__)


class LPSearch:
    """The LPs and ForceSolvers of the ``lp`` engine, built on first use and re-used.

    Args:
        lp_solver: cvxpy name of the balance-LP solver (default HiGHS).
        qp_solver: ForceSolver solver (or solvers, tried in turn until one succeeds) of the
            l2, l1 and nnls problems; default DAQP, then PIQP, then Clarabel.
    """

    def __init__(self, lp_solver: str = DEFAULT_LP_SOLVER, qp_solver=DEFAULT_QP_SOLVERS):
        if not isinstance(lp_solver, str) or not lp_solver.strip():
            raise InputError(f"lp_solver must be a solver name, got {lp_solver!r}")
        self.lp_solver = lp_solver.upper()
        chain = [qp_solver] if isinstance(qp_solver, str) else list(qp_solver)
        if not chain:
            raise InputError("give at least one QP solver")
        self.chain = chain
        self.qp_solver = chain[0]
        self._lps: dict[bool, BalanceLP] = {}
        self._blocks: dict[bool, BlockBalanceLP] = {}
        self._chains: dict[str, list] | None = None
        self._l1s: dict[tuple, object] = {}

    def _force(self, formulation: str, problem):
        """Solve with the first solver of the chain that succeeds, in column-normalised variables.

        The chain solves the problem in x_i = ‖g_i‖ F_i (unit columns, bounds times ‖g_i‖;
        :func:`normalised`), where ``l2`` is ``activation`` with F0 = ‖g_i‖: the same
        objective of the same forces, so the same minimiser, on data that do not depend on a
        muscle's strength. ``l1`` would need the weights 1 / ‖g_i‖, which are the
        formulation's parameters (a ForceSolver per target), so it is solved in SI variables
        first and in normalised ones only when no solver of the chain succeeds there. Every
        normalised answer is unscaled and checked again in the original units
        (:func:`unscaled`). The last failure is returned when no solver succeeds.
        """
        if self._chains is None:
            from eomopt.solvers.engine import ForceSolver

            self._solver = ForceSolver
            self._chains = {f: [ForceSolver(f, s) for s in self.chain] for f in ("activation", "l1", "nnls")}
        scaled, norms = normalised(problem)
        if formulation == "l1":
            sol = self._first(formulation, problem, ((fs, problem, None) for fs in self._chains["l1"]))
            if sol.ok:
                return sol
            tries = ((self._l1(norms, k), scaled, norms) for k in range(len(self.chain)))
        else:
            tries = ((fs, scaled, norms) for fs in self._chains["activation" if formulation == "l2" else formulation])
        return self._first(formulation, problem, tries)

    @staticmethod
    def _first(formulation, problem, tries):
        """The first optimal Solution of (ForceSolver, problem solved, column norms or None) in turn, else the last."""
        sol = None
        for fs, solved, norms in tries:
            sol = fs.solve(solved)
            if norms is not None:
                sol = unscaled(sol, problem, norms, formulation, fs.rtol)
            if sol.ok:
                return sol
            logger.info("%s/%s on %s%s: %s %s; trying the next solver", formulation, fs.solver_name,
                        subset_label(np.flatnonzero(problem.active)), "" if norms is None else " (normalised)",
                        sol.status, sol.message)
        return sol

    def _l1(self, norms, k: int):
        """The k-th l1 ForceSolver of the chain with the weights 1 / ‖g_i‖ (their largest 1) of the
        normalised variables, made when first needed and kept for the columns of the last few
        targets (the 63 subsets of a target share them)."""
        w = 1.0 / norms
        key = (tuple((w / w.max()).tolist()), k)
        fs = self._l1s.get(key)
        if fs is None:
            if len(self._l1s) >= 16:
                self._l1s.clear()
            fs = self._l1s[key] = self._solver("l1", self.chain[k], weights=np.array(key[0]))
        return fs

    def _block(self, bounded: bool) -> BlockBalanceLP:
        if bounded not in self._blocks:
            self._blocks[bounded] = BlockBalanceLP(bounded, self.lp_solver)
        return self._blocks[bounded]

    def _lp(self, bounded: bool) -> BalanceLP:
        if bounded not in self._lps:
            self._lps[bounded] = BalanceLP(bounded, self.lp_solver)
        return self._lps[bounded]

    def search(self, base, cands, *, bounded: bool, rtol: float, inertia) -> SearchResult:
        """Settle every subset of ``cands`` for the ForceProblem ``base`` (all muscles active): a
        SearchResult of one target (without its ForceProblem: the caller adds it), the other
        subsets' rows unsettled and not ``tested``.

        Minimality is judged among the tested subsets (the message says so when some
        proper subset was not tested, or was not settled). ``inertia`` None: no off-axis
        rotation (NaN).
        """
        results = self.settle(base, cands, bounded=bounded, rtol=rtol, inertia=inertia)
        balanced = {s for s, r in results.items() if r.balanced}
        unsettled = {s for s, r in results.items() if r.status == "error"}
        arrays = empty_arrays(1)
        patch(arrays, 0, results)
        message = np.full((1, 63), "", dtype=object)
        lp_solver = np.full((1, 63), self.lp_solver.lower(), dtype=object)
        qp_solver = np.full((1, 63), "", dtype=object)
        for sub in cands:
            r, k = results[sub], INDEX[sub]
            msgs = [r.message] if r.message else []
            if r.balanced:
                proper = proper_subsets(sub)
                minimal = not any(o in balanced for o in proper)
                arrays["minimal"][0, k] = minimal
                if minimal:
                    if any(o not in results for o in proper):
                        msgs.append("minimality judged among tested subsets only")
                    failed = [o for o in proper if o in unsettled]
                    if failed:
                        msgs.append("minimal unless " + ", ".join(map(subset_label, failed))
                                    + " (not settled) balances")
            message[0, k] = "; ".join(msgs)
            lp_solver[0, k] = r.balance_solver or self.lp_solver.lower()
            qp_solver[0, k] = r.solver
        return SearchResult(**arrays, message=message, lp_solver=lp_solver, qp_solver=qp_solver,
                            fallback=np.zeros(1, dtype=bool), tested=tested_mask(cands), bounded=bounded, rtol=rtol,
                            engine="lp", solutions={(0, INDEX[sub]): (r.l2, r.l1, r.nnls) for sub, r in results.items()},
                            inertia=np.array([np.nan if inertia is None else float(inertia)]))

    def settle(self, base, cands, *, bounded: bool, rtol: float, inertia) -> dict:
        """{subset: SubsetResult} of every subset of ``cands``, minimality not judged (all ``minimal`` False).

        :meth:`search` judges it among ``cands``; the exact engine's fallback
        (:func:`eomopt.analysis.search_exact.search_many`) among all 63 subsets, most of
        them settled by the engine.
        """
        lower = base.lower if bounded else None
        upper = base.upper if bounded else None
        try:
            lp = self._block(bounded).solve(base.G, base.torque, base.lower, base.upper)
        except Exception as exc:  # fall back to one LP per subset
            logger.warning("block balance LP failed (%s); solving one LP per subset", exc)
            lp = {}
        return {sub: self._one(base, sub, bounded, lower, upper, rtol, inertia, lp.get(sub)) for sub in cands}

    def _one(self, base, sub, bounded, lower, upper, rtol, inertia, lp=None) -> SubsetResult:
        """Settle one subset (``lp`` = its (d_S, y) from the block LP, if solved there).

        Any failure becomes a row with status ``error`` (never balanced).
        """
        mask = subset_mask(sub)
        try:
            if lp is not None:
                dist, y = lp
            else:
                dist, _, y = self._lp(bounded).solve(base.G, base.torque, base.lower, base.upper, mask)
        except Exception as exc:  # a solver failure is a result, never a crash
            logger.warning("balance LP failed for %s: %s", subset_label(sub), exc)
            return SubsetResult(sub, "error", False, message=f"balance LP: {type(exc).__name__}: {exc}"[:300],
                                balance_solver=self.lp_solver.lower())
        problem = replace(base, active=mask)
        if dist <= rtol:
            return self._balanced(problem, sub, dist, rtol, lower, upper, inertia)
        return self._unbalanced(problem, sub, dist, y, bounded, lower, upper, inertia)

    def _balanced(self, problem, sub, dist, rtol, lower, upper, inertia) -> SubsetResult:
        l2 = self._force("l2", problem)
        l1 = self._force("l1", problem)
        near = []
        if not (l2.ok and l1.ok):  # T may be out of reach by <= rtol: the forces of the nearest point
            l2, l1, near = self._nearest(problem, rtol, l2, l1)
        margin = balance_margin(problem.G, problem.torque, sub, lower, upper)
        msgs = [f"{sol.formulation}: {sol.status} {sol.message}".strip() for sol in (l2, l1) if not sol.ok]
        if msgs:  # the LP says balanced, but without certified forces the row is not settled
            msgs.insert(0, f"balance LP d_S = {dist:.2e} <= rtol, but the forces failed")
            return SubsetResult(sub, "error", False, distance_rel=dist, l2=l2, l1=l1, message="; ".join(msgs),
                                balance_solver=self.lp_solver.lower())
        msgs += near
        if margin < -1e-6:
            msgs.append(f"balance LP and facet margin disagree (margin {margin:.2e})")
        margin_arms = arm_margin(problem.G, problem.torque, sub)
        residual = problem.G @ l2.forces - problem.torque
        off = _offaxis(residual, problem.torque, inertia)
        return SubsetResult(sub, "ok", True, distance_rel=dist, margin=margin, margin_arms=margin_arms, l2=l2, l1=l1,
                            residual_Nm=residual, offaxis_deg=off, message="; ".join(msgs),
                            balance_solver=self.lp_solver.lower())

    def _nearest(self, problem, rtol, l2, l1):
        """(l2, l1, messages) at the nearest point T* = G F_nnls of the set, when T is out of its reach.

        A set with d_S <= rtol need not reach T itself; its l2 and l1 forces are then those
        of T* (the exact engine's choice too), provided T* passes the balance test itself,
        ‖T* − T‖∞ <= rtol ‖T‖. The Solutions keep T as their target, with the residual
        G F − T recomputed; the given ones are returned when there is no such T*.
        """
        nnls = self._force("nnls", problem)
        if not nnls.ok:
            return l2, l1, [f"nearest point: nnls {nnls.status} {nnls.message}".strip()]
        target = problem.G @ nnls.forces
        off = float(np.abs(target - problem.torque).max()) / problem.torque_norm
        if not off <= rtol:
            return l2, l1, [f"nearest point |T* - T|inf / |T| = {off:.2e} > rtol"]
        at = replace(problem, torque=target)
        out = []
        for name in ("l2", "l1"):
            sol = self._force(name, at)
            if np.isfinite(sol.forces).all():
                feas = feasibility(problem, sol.forces)
                sol = replace(sol, torque_target=problem.torque, torque_achieved=feas.achieved,
                              residual_Nm=feas.residual_Nm, residual_rel=feas.residual_rel)
            out.append(sol)
        return out[0], out[1], [f"T is out of reach by {off:.2e} |T| (<= rtol): the forces of the nearest point "
                                f"T* = G F_nnls"]

    def _unbalanced(self, problem, sub, dist, y, bounded, lower, upper, inertia) -> SubsetResult:
        msgs = []
        if not bounded:
            y = tilt(problem.G[:, list(sub)], y, problem.torque)
        ny = safe_norm(y)
        y = y / ny if ny > 0 else y
        ok, gap = verify_certificate(problem.G, problem.torque, y, sub, lower, upper)
        status = "ok" if ok else "unproven"
        if not ok:
            msgs.append(f"certificate failed its check (gap {gap:.3e} N·m)")
        nnls = self._force("nnls", problem)
        if nnls.ok:
            residual = problem.G @ nnls.forces - problem.torque
            off = _offaxis(residual, problem.torque, inertia)
        else:
            residual, off = np.full(3, np.nan), np.full(3, np.nan)
            msgs.append(f"nnls: {nnls.status} {nnls.message}".strip())
            status = "error"
        return SubsetResult(sub, status, False, distance_rel=dist, nnls=nnls, certificate=y,
                            certificate_gap_Nm=gap, certificate_ok=ok, residual_Nm=residual, offaxis_deg=off,
                            message="; ".join(msgs), balance_solver=self.lp_solver.lower())


def _offaxis(residual, torque, inertia) -> np.ndarray:
    return np.full(3, np.nan) if inertia is None else offaxis_rotation(residual, torque, inertia)


def normalised(problem):
    """(problem in column-normalised variables, the column norms ‖g_i‖ (N·m per unit F)).

    x_i = ‖g_i‖ F_i: G becomes G / ‖g_i‖ (unit columns), the bounds are multiplied by
    ‖g_i‖ and F0 is ‖g_i‖ (so that Σ (x_i / F0_i)² = ‖F‖²); a zero column keeps norm 1.
    """
    norms = np.hypot.reduce(problem.G, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    with np.errstate(over="ignore"):
        upper = problem.upper * norms
    return replace(problem, G=problem.G / norms, lower=problem.lower * norms, upper=upper, f0=norms), norms


def unscaled(sol, problem, norms, formulation: str, rtol: float):
    """The Solution of the normalised problem as one of ``problem`` (formulation ``formulation``),
    with the forces F = x / ‖g_i‖ checked again in the original units by the solvers' one checker
    (:func:`eomopt.solvers.assess.assess`: the torque residual for the formulations that require
    G F = T, the bounds, the objective from F, the optimality gap of the normalised solve, which
    a positive scaling of the objective leaves unchanged). An answer that fails becomes
    ``inaccurate``; one that was not optimal keeps its status and message. A Farkas certificate y
    of an infeasible answer is one of the original problem too (y·Ĝx = y·G F).
    """
    form = get_formulation(formulation)
    if not np.isfinite(sol.forces).all():  # no forces: nothing to unscale
        return replace(sol, formulation=form.name)
    checked = assess([problem], (sol.forces / norms)[None], formulation=form, rtol=rtol, claims=["optimal"],
                     solver=sol.solver, solver_version=sol.solver_version, solver_status=[sol.solver_status],
                     build_time_s=sol.build_time_s, solve_time_s=sol.solve_time_s, gaps=[sol.optimality_gap])[0]
    if sol.status != "optimal":
        return replace(checked, status=sol.status, message=sol.message, certified=False)
    if checked.status != "optimal":
        return replace(checked, message=f"{checked.message} in the original units")
    return checked
