"""ForceSolver.solve_many: many ForceProblems (one exact-engine call), each the checked Solution solve gives."""

from __future__ import annotations

from dataclasses import replace
from itertools import combinations

import numpy as np
import pytest

from eomopt.errors import FormulationError, InputError
from eomopt.formulations import formulation_names, get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.solvers.engine import FALLBACK_STATUSES, ForceSolver

#: The formulations with an exact kernel (formulation.kernel is not None).
EXACT_FORMULATIONS = tuple(n for n in formulation_names() if get_formulation(n).kernel)
#: (formulation, solver) pairs of the record-equality tests: the exact engine, general solvers, a closed form.
PAIRS = [("l2", "exact"), ("nnls", "exact"), ("l1", "exact"), ("l2", "clarabel"), ("l2", "qpsolvers:daqp"),
         ("pinv", "numpy"), ("cardinality", "exact")]


def _problems(model, hill=False):
    """The six motions at three gazes (18 problems)."""
    return [force_problem(model, motion=m, orientation=(yaw, pitch, 0), hill=hill)
            for m in MOTIONS for yaw, pitch in ((0, 0), (20, -10), (-25, 15))]


def _record(sol) -> dict:
    """A Solution's row without its timings, with the certificate direction (for equality of records; NaN: none)."""
    row = {k: v for k, v in sol.row().items() if not k.endswith("time_s")}
    row["certificate"] = None if np.isnan(sol.certificate).all() else tuple(sol.certificate.tolist())
    return row


def _assert_same_records(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        rx, ry = _record(x), _record(y)
        assert rx.keys() == ry.keys()
        for k in rx:
            same = rx[k] == ry[k] or (isinstance(rx[k], float) and np.isnan(rx[k]) and np.isnan(ry[k]))
            assert same, (k, rx[k], ry[k])


class _Nudged:
    """A backend whose answers to programs with a negative last torque row (abduction) are 1 % off: inexact."""

    def __init__(self, backend):
        self._backend = backend

    def __getattr__(self, name):
        return getattr(self._backend, name)

    @staticmethod
    def _nudge(program, raw):
        if raw.x is not None and program.n_eq and program.b[-1] < 0:
            return replace(raw, x=raw.x * 1.01)
        return raw

    def solve(self, program, settings):
        return self._nudge(program, self._backend.solve(program, settings))

    def solve_many(self, programs, settings):
        return [self._nudge(p, r) for p, r in zip(programs, self._backend.solve_many(programs, settings))]


@pytest.mark.parametrize("hill", [False, True])
@pytest.mark.parametrize("name", EXACT_FORMULATIONS)
def test_solve_many_equals_clarabel(kim, name, hill):
    """Every formulation the engine solves gives Clarabel's forces through solve_many, certified."""
    problems = _problems(kim, hill)
    batch = ForceSolver(name, "exact").solve_many(problems)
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


@pytest.mark.parametrize("formulation,solver", PAIRS)
def test_solve_is_solve_many_of_one(kim, formulation, solver):
    """solve(p) gives the record of solve_many([p])[0], field for field."""
    fs = ForceSolver(formulation, solver)
    for p in (force_problem(kim, motion="adduction", hill=True), force_problem(kim, motion="elevation", muscles="LR")):
        _assert_same_records([fs.solve(p)], fs.solve_many([p]))


@pytest.mark.parametrize("solver", ["exact", "clarabel", "qpsolvers:daqp"])
def test_mixed_list_gives_the_records_of_one_by_one(kim, solver):
    """solve_many on feasible, infeasible and inexact problems returns the records of solve one by one."""
    problems = [force_problem(kim, motion="adduction"), force_problem(kim, motion="abduction"),
                force_problem(kim, motion="adduction", muscles="LR"), force_problem(kim, torque=[0.0, 0.0, 0.0]),
                force_problem(kim, motion="elevation", hill=True, orientation=(15, 5, 0))]
    fs = ForceSolver("l2", solver)
    fs.backend = _Nudged(fs.backend)
    many = fs.solve_many(problems)
    assert [s.status for s in many] == ["optimal", "inaccurate", "infeasible", "optimal", "optimal"]
    _assert_same_records(many, [fs.solve(p) for p in problems])


@pytest.mark.parametrize("name", EXACT_FORMULATIONS)
def test_one_kernel_call_gives_the_records_of_one_by_one(kim, name):
    """On the exact engine, every formulation's batch (Hill bounds, muscle subsets, gazes) equals solve one by one."""
    problems = [force_problem(kim, motion=m, orientation=o, hill=h, muscles=mu)
                for m in ("adduction", "depression", "extorsion") for o in ((0, 0, 0), (20, -10, 0))
                for h, mu in ((False, None), (True, "MR,SR,IR,LR"), (True, "SR,IO"))]
    fs = ForceSolver(name, "exact")
    _assert_same_records(fs.solve_many(problems), [fs.solve(p) for p in problems])


def test_the_engine_is_called_once_for_many(kim, monkeypatch):
    """solve_many hands every program to one solve_batch call."""
    import eomopt.exact as exact

    calls = []
    real = exact.solve_batch

    def spy(*args, **kwargs):
        calls.append(len(args[0]))
        return real(*args, **kwargs)

    monkeypatch.setattr(exact, "solve_batch", spy)
    sols = ForceSolver("l2", "exact").solve_many(_problems(kim))
    assert calls == [18] and all(s.ok for s in sols)


def test_a_raising_batch_call_is_retried_program_by_program(kim, monkeypatch):
    """A batch call that raises costs nothing: each program is solved alone, with the same records."""
    import eomopt.exact as exact

    problems = _problems(kim)[:4]
    ref = ForceSolver("l2", "exact").solve_many(problems)

    def boom(*args, **kwargs):
        raise RuntimeError("kernel exploded")

    monkeypatch.setattr(exact, "solve_batch", boom)
    _assert_same_records(ForceSolver("l2", "exact").solve_many(problems), ref)


def test_rows_have_solution_fields(kim):
    """A solve_many Solution writes the same row keys as a general solver's."""
    p = force_problem(kim, motion="adduction")
    assert ForceSolver("l2", "exact").solve_many([p, p])[0].row().keys() == \
        ForceSolver("l2", "clarabel").solve(p).row().keys()


def test_infeasible_subset_has_farkas_certificate(kim):
    """A subset that cannot make the torque is infeasible with a checked certificate, not a failure."""
    p = force_problem(kim, motion="adduction", muscles="LR")
    sol = ForceSolver("l2", "exact").solve_many([p, force_problem(kim, motion="elevation")])[0]
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0
    y = sol.certificate
    # y·T > max over F >= 0 on LR of y·(G F) = 0 when y·g_LR <= 0
    assert y @ p.torque > 0 and y @ p.G[:, 0] <= 0


def test_zero_torque_gives_zero_forces(kim):
    """Zero torque among others: exactly zero forces, optimal, empty support."""
    p = force_problem(kim, torque=[0.0, 0.0, 0.0])
    sol = ForceSolver("l2", "exact").solve_many([force_problem(kim, motion="adduction"), p])[1]
    assert sol.status == "optimal" and np.all(sol.forces == 0) and sol.support == ()


def test_l1_weights_are_used(kim):
    """The formulation's parameters reach the engine: a heavy MR weight moves force off MR (objective as Clarabel's)."""
    p = force_problem(kim, motion="adduction")
    heavy_form = get_formulation("l1", weights=[1, 1e3, 1, 1, 1, 1])
    plain = ForceSolver("l1", "exact").solve_many([p, p])[0]
    heavy = ForceSolver(heavy_form, "exact").solve_many([p, p])[0]
    ref = ForceSolver(heavy_form, "clarabel").solve(p)
    assert heavy.forces[1] < plain.forces[1]
    assert abs(heavy.objective - ref.objective) <= 1e-6 * abs(ref.objective)


def test_exact_refuses_formulations_without_a_kernel():
    """pinv on the exact engine is refused by name."""
    with pytest.raises(FormulationError, match="solver 'exact' cannot solve"):
        ForceSolver("pinv", "exact")


def test_empty_list_is_empty():
    """No problems, no solutions: a Solution of no case."""
    sols = ForceSolver("l2", "exact").solve_many([])
    assert len(sols) == 0 and sols.forces.shape == (0, 6) and list(sols) == []


def test_a_problem_the_formulation_cannot_take_raises(kim):
    """One problem the formulation refuses makes solve_many raise its FormulationError, as solve does."""
    bad = force_problem(kim, motion="adduction")
    with pytest.raises(FormulationError):
        ForceSolver("pinv-augmented").solve_many([force_problem(kim, motion="adduction", muscles="MR,LR,SR"),
                                                  replace(bad, motion=None)])


def test_engine_answer_missing_torque_is_inaccurate(kim, monkeypatch):
    """The engine's word is checked: forces that miss T are inaccurate, never optimal."""
    import eomopt.exact as exact

    real = exact.solve_batch

    def wrong(*args, **kwargs):
        res = real(*args, **kwargs)
        res.forces[:] *= 1.01
        return res

    monkeypatch.setattr(exact, "solve_batch", wrong)
    p = force_problem(kim, motion="adduction")
    sol = ForceSolver("l2", "exact").solve_many([p, p])[0]
    assert sol.status == "inaccurate" and not sol.certified and "G F - T" in sol.message


def _uncertified(monkeypatch):
    """Make the engine report the first case of every call as uncertified (not_converged)."""
    import eomopt.exact as exact

    for name in ("solve_batch", "solve_one"):
        real = getattr(exact, name)

        def uncertified(*args, _real=real, **kwargs):
            res = _real(*args, **kwargs)
            res.status[0] = "not_converged"
            return res

        monkeypatch.setattr(exact, name, uncertified)


@pytest.mark.parametrize("many", [True, False], ids=["solve_many", "solve"])
def test_uncertified_case_goes_to_the_fallback_and_says_so(kim, monkeypatch, many):
    """The one fallback rule, on both paths: a not_converged case is the fallback's checked Solution, flagged."""
    _uncertified(monkeypatch)
    problems = [force_problem(kim, motion="adduction"), force_problem(kim, motion="elevation")]
    fs = ForceSolver("l2", "exact", rtol=1e-6, fallback="clarabel")
    first = fs.solve_many(problems)[0] if many else fs.solve(problems[0])
    ref = ForceSolver("l2", "clarabel", rtol=1e-6).solve(problems[0])
    assert first.solver == "clarabel" and first.solver_status.startswith("fallback:clarabel:")
    assert first.status == ref.status == "optimal" and np.allclose(first.forces, ref.forces, rtol=0, atol=1e-12)
    assert first.message.startswith("exact: not_converged (the exact engine could not certify")


def test_fallback_leaves_settled_cases_alone(kim, monkeypatch):
    """Only the unsettled case is handed on: the others keep the engine's record."""
    _uncertified(monkeypatch)
    problems = [force_problem(kim, motion="adduction"), force_problem(kim, motion="elevation"),
                force_problem(kim, motion="adduction", muscles="LR")]
    sols = ForceSolver("l2", "exact", fallback="clarabel").solve_many(problems)
    assert sols[0].solver_status.startswith("fallback:")
    assert sols[1].solver_status == "optimal (KKT certified)" and sols[1].certified
    assert sols[2].status == "infeasible" and sols[2].solver == "exact"


def test_fallback_settles_inaccurate_answers(kim, monkeypatch):
    """inaccurate is in the fallback rule: an engine answer that misses T is replaced by Clarabel's optimal one."""
    import eomopt.exact as exact

    assert FALLBACK_STATUSES == ("error", "not_converged", "inaccurate")
    real = exact.solve_one

    def wrong(*args, **kwargs):
        res = real(*args, **kwargs)
        res.forces[:] *= 1.01
        return res

    monkeypatch.setattr(exact, "solve_one", wrong)
    sol = ForceSolver("l2", "exact", fallback="clarabel").solve(force_problem(kim, motion="adduction"))
    assert sol.status == "optimal" and sol.solver == "clarabel" and sol.message.startswith("exact: inaccurate")


def test_fallback_disabled_leaves_not_converged(kim, monkeypatch):
    """Without a fallback an uncertified case is not_converged, never infeasible."""
    _uncertified(monkeypatch)
    p = force_problem(kim, motion="adduction")
    sol = ForceSolver("l2", "exact", fallback=None).solve_many([p, p])[0]
    assert sol.status == "not_converged" and np.isnan(sol.forces).all()


def test_physiological_formulation_in_activations(kim):
    """The physiological formulation (variables: activations) gives the same records many at once and one by one,
    optimal, with tensions inside the Hill bounds."""
    fs = ForceSolver("physiological", "exact")
    problems = _problems(kim, hill=True)[:6]
    many = fs.solve_many(problems)
    _assert_same_records(many, [fs.solve(p) for p in problems])
    for p, sol in zip(problems, many):
        assert sol.ok and sol.certified
        assert np.all(sol.forces >= p.lower - 1e-12) and np.all(sol.forces <= p.upper + 1e-12)


def test_cardinality_and_fewest_muscles_many_equal_one_by_one(kim):
    """cardinality and fewest-muscles through solve_many: the certified enumeration answers of solve."""
    probs = [force_problem(kim, motion=m) for m in ("adduction", "elevation")]
    for name in ("cardinality", "fewest-muscles"):
        fs = ForceSolver(name)
        sols = fs.solve_many(probs)
        assert all(s.certified and s.solver == "exact" for s in sols)
        _assert_same_records(sols, [fs.solve(p) for p in probs])


def test_cardinality_on_a_subset_with_hill_bounds(kim):
    """cardinality (k = 3) on four muscles with Hill bounds: the least ‖F‖² over the four 3-muscle boxes, each solved
    by Clarabel (the boxes were built with upper < lower for the switched-off muscles, which raised)."""
    p = force_problem(kim, motion="adduction", hill=True, muscles="MR,SR,IR,LR")
    sol = ForceSolver("cardinality").solve(p)
    clarabel = ForceSolver("l2", "clarabel")
    best = np.inf
    for subset in combinations(np.flatnonzero(p.active), 3):
        inside = np.zeros(6, dtype=bool)
        inside[list(subset)] = True
        box = replace(p, upper=np.where(inside, p.upper, p.lower))
        ref = clarabel.solve(box)
        if ref.ok:
            best = min(best, float(ref.forces @ ref.forces))
    assert sol.ok and sol.certified
    assert sol.forces @ sol.forces == pytest.approx(best, rel=1e-6)


@pytest.mark.parametrize("bad", [0, 1, 2, float("nan"), "x", True])
def test_rtol_is_validated(bad):
    """ForceSolver refuses an rtol that is not a number strictly between 0 and 1, naming it."""
    with pytest.raises(InputError, match="rtol must be a number between 0 and 1"):
        ForceSolver("l2", "exact", rtol=bad)


def test_the_sweep_solver_falls_back_where_clarabel_can_solve():
    """The sweep's exact ForceSolver falls back to Clarabel for QPs and LPs, to nothing for the enumerated subsets."""
    from eomopt.analysis.sweep import tasks

    assert tasks.batch_solver("l2", 1e-6).fallback == "clarabel"
    assert tasks.batch_solver("l1", 1e-6).fallback == "clarabel"
    assert tasks.batch_solver("cardinality", 1e-6).fallback is None
