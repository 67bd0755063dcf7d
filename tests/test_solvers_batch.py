"""BatchSolver: many ForceProblems in one exact-engine call, each a checked Solution."""

from __future__ import annotations

import numpy as np
import pytest

from eomopt.errors import FormulationError
from eomopt.formulations import formulation_names, get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.solvers.batch import BatchSolver
from eomopt.solvers.engine import ForceSolver

#: The formulations with an exact kernel (formulation.kernel is not None).
EXACT_FORMULATIONS = tuple(n for n in formulation_names() if get_formulation(n).kernel)


def _problems(model, hill=False):
    """The six motions at three gazes (18 problems)."""
    return [force_problem(model, motion=m, orientation=(yaw, pitch, 0), hill=hill)
            for m in MOTIONS for yaw, pitch in ((0, 0), (20, -10), (-25, 15))]


@pytest.mark.parametrize("hill", [False, True])
@pytest.mark.parametrize("name", EXACT_FORMULATIONS)
def test_batch_equals_clarabel(kim, name, hill):
    """Every formulation the engine solves gives Clarabel's forces, certified."""
    problems = _problems(kim, hill)
    batch = BatchSolver(name).solve(problems)
    reference = ForceSolver(name, "clarabel")
    for p, sol in zip(problems, batch):
        ref = reference.solve(p)
        assert sol.status == ref.status
        if not ref.ok:
            continue
        assert sol.certified and sol.solver == "exact"
        if name == "nnls":  # the tie-broken minimiser is ill-conditioned: compare what it delivers
            T = np.linalg.norm(p.torque)
            assert np.linalg.norm(p.G @ (sol.forces - ref.forces)) / T < 1e-6
            tie = lambda F: np.sum((p.G @ F - p.torque) ** 2) + 1e-9 * np.max(np.abs(p.G)) ** 2 * F @ F  # noqa: E731
            assert tie(sol.forces) <= tie(ref.forces) * (1 + 1e-9)
        else:
            scale = max(float(np.max(np.abs(ref.forces))), 1e-300)
            assert np.max(np.abs(sol.forces - ref.forces)) / scale < 1e-5


def test_rows_have_solution_fields(kim):
    """A batch Solution writes the same row keys as a ForceSolver's."""
    p = force_problem(kim, motion="adduction")
    assert BatchSolver("l2").solve([p])[0].row().keys() == ForceSolver("l2", "clarabel").solve(p).row().keys()


def test_infeasible_subset_has_farkas_certificate(kim):
    """A subset that cannot make the torque is infeasible with a checked certificate, not a failure."""
    p = force_problem(kim, motion="adduction", muscles="LR")
    sol = BatchSolver("l2").solve([p])[0]
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0
    y = sol.certificate
    # y·T > max over F >= 0 on LR of y·(G F) = 0 when y·g_LR <= 0
    assert y @ p.torque > 0 and y @ p.G[:, 0] <= 0


def test_zero_torque_gives_zero_forces(kim):
    """Zero torque: exactly zero forces, optimal."""
    p = force_problem(kim, torque=[0.0, 0.0, 0.0])
    sol = BatchSolver("l2").solve([p])[0]
    assert sol.status == "optimal" and np.all(sol.forces == 0) and sol.support == ()


def test_l1_weights_and_elastic_rho_are_used(kim):
    """The formulation's parameters reach the engine: a heavy MR weight moves force off MR."""
    p = force_problem(kim, motion="adduction")
    plain = BatchSolver("l1").solve([p])[0]
    heavy = BatchSolver(get_formulation("l1", weights=[1, 1e3, 1, 1, 1, 1])).solve([p])[0]
    ref = ForceSolver(get_formulation("l1", weights=[1, 1e3, 1, 1, 1, 1]), "clarabel").solve(p)
    assert heavy.forces[1] < plain.forces[1]
    assert abs(heavy.objective - ref.objective) <= 1e-6 * abs(ref.objective)


def test_refuses_formulations_the_engine_does_not_solve():
    """pinv and the mixed-integer formulations are refused by name."""
    with pytest.raises(FormulationError, match="has no exact kernel"):
        BatchSolver("pinv")


def test_empty_batch_is_empty():
    """No problems, no solutions (and no engine call)."""
    assert BatchSolver("l2").solve([]) == []


def test_engine_answer_missing_torque_is_inaccurate(kim, monkeypatch):
    """The engine's word is checked: forces that miss T are inaccurate, never optimal."""
    import eomopt.exact as exact

    real = exact.solve_batch

    def wrong(*args, **kwargs):
        res = real(*args, **kwargs)
        res.forces[:] *= 1.01
        return res

    monkeypatch.setattr(exact, "solve_batch", wrong)
    sol = BatchSolver("l2").solve([force_problem(kim, motion="adduction")])[0]
    assert sol.status == "inaccurate" and not sol.certified and "G F - T" in sol.message


def _uncertified(monkeypatch):
    """Make the engine report its first case as uncertified (not_converged)."""
    import eomopt.exact as exact

    real = exact.solve_batch

    def uncertified(*args, **kwargs):
        res = real(*args, **kwargs)
        res.status[0] = "not_converged"
        return res

    monkeypatch.setattr(exact, "solve_batch", uncertified)


def test_uncertified_case_goes_to_the_fallback_and_says_so(kim, monkeypatch):
    """A case the engine cannot certify is solved by the fallback at this rtol, flagged, the others untouched."""
    _uncertified(monkeypatch)
    problems = [force_problem(kim, motion="adduction"), force_problem(kim, motion="elevation")]
    first, second = BatchSolver("l2", rtol=1e-6).solve(problems)
    ref = ForceSolver("l2", "clarabel", rtol=1e-6).solve(problems[0])
    assert first.solver == "exact" and first.solver_status.startswith("fallback:clarabel")
    assert first.status == ref.status and np.allclose(first.forces, ref.forces, rtol=0, atol=1e-12)
    assert "clarabel's answer" in first.message
    assert second.solver_status == "optimal" and second.certified


def test_fallback_disabled_leaves_not_converged(kim, monkeypatch):
    """Without a fallback an uncertified case is not_converged, never infeasible."""
    _uncertified(monkeypatch)
    sol = BatchSolver("l2", fallback=None).solve([force_problem(kim, motion="adduction")])[0]
    assert sol.status == "not_converged" and np.isnan(sol.forces).all()


def test_the_kernel_takes_the_formulations_code_and_parameters(kim, monkeypatch):
    """BatchSolver hands the kernel the formulation object itself (its code and parameters), not a copy of them."""
    import eomopt.exact as exact

    seen = {}
    real = exact.solve_batch

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(exact, "solve_batch", spy)
    form = get_formulation("elastic", rho=3e-4)
    BatchSolver(form).solve([force_problem(kim, motion="adduction")])
    assert seen["formulation"] is form and form.kernel_params() == {"rho": 3e-4}


def test_a_formulation_in_other_variables_supplies_its_kernel_case(kim):
    """A formulation whose variables are not the forces (x = F / 2 here, as activations are for the physiological
    formulations) gives the kernel its own arrays (kernel_case) and maps x back (forces): same forces as activation."""
    import numpy as np

    from eomopt.formulations.convex import Activation

    class Halved(Activation):
        name = "halved"

        def kernel_case(self, problem):
            return dict(G=problem.G * 2.0, torque=problem.torque, lower=problem.lower / 2, upper=problem.upper / 2,
                        active=problem.active, f0=problem.f0 / 2)

        def forces(self, problem, x):
            return 2.0 * np.asarray(x[:6], dtype=float)

    problems = _problems(kim, hill=True)[:6]
    mine = BatchSolver(Halved()).solve(problems)
    ref = BatchSolver("activation").solve(problems)
    for a, b in zip(mine, ref):
        assert a.status == b.status == "optimal" and a.certified
        np.testing.assert_allclose(a.forces, b.forces, rtol=1e-12, atol=1e-15 * np.abs(b.forces).max())


def test_batch_solver_enumerates_cardinality_and_fewest_muscles(kim):
    """BatchSolver('cardinality') gives the ForceSolver's certified enumeration answers, case by case."""

    probs = [force_problem(kim, motion=m) for m in ("adduction", "elevation")]
    for name in ("cardinality", "fewest-muscles"):
        sols = BatchSolver(name).solve(probs)
        refs = [ForceSolver(name).solve(p) for p in probs]
        assert all(s.certified and s.solver == "exact" for s in sols)
        assert [s.objective for s in sols] == [r.objective for r in refs]


@pytest.mark.parametrize("bad", [0, 1, 2, float("nan"), "x", True])
def test_rtol_is_validated_as_force_solver_does(bad):
    """BatchSolver refuses an rtol that is not a number strictly between 0 and 1, naming it (ForceSolver's rule)."""
    from eomopt.errors import InputError

    with pytest.raises(InputError, match="rtol must be a number between 0 and 1"):
        BatchSolver("l2", rtol=bad)
    with pytest.raises(InputError, match="rtol must be a number between 0 and 1"):
        ForceSolver("l2", rtol=bad)
