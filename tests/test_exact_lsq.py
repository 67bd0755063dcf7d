"""Tests of eomopt.exact.lsq: bounded least squares against scipy and eomopt's nnls formulation."""

from __future__ import annotations

import numpy as np
import pytest
from exact_cases import DERANDOMISED, cases, geometry
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from eomopt.exact import solve_batch
from eomopt.exact.layout import D_A, D_B, D_EPS, D_L, D_U, new_work
from eomopt.exact.lsq import LSQ_OK, bvls
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import ForceProblem
from eomopt.solvers.engine import ForceSolver


def bvls_numpy(A, b, lower=None, upper=None, eps=None):
    """The engine's BVLS kernel on one (3, 6) problem, from Python: returns (x, code)."""
    D, W, IW = new_work()
    D[D_A:D_A + 3] = np.asarray(A, dtype=float)
    D[D_B, :3] = b
    D[D_L] = 0.0 if lower is None else lower
    D[D_U] = np.inf if upper is None else upper
    D[D_EPS] = 0.0 if eps is None else eps
    code, _ = bvls(D, W, IW, 0b111111, D_EPS, 0)
    return W[0, :6].copy(), int(code)


pytestmark = pytest.mark.usefixtures("quiet_solvers")


@DERANDOMISED
@given(seed=st.integers(0, 2**31 - 1), bounded=st.booleans(), tie=st.booleans())
def test_bvls_matches_scipy(seed, bounded, tie):
    """BVLS reaches scipy's lsq_linear (bvls, tol 1e-14) objective to 1e-12 relative, on random 3×6 data."""
    rng = np.random.default_rng(seed)
    A, b = rng.normal(size=(3, 6)), rng.normal(size=3)
    lower = rng.uniform(0, 0.05, 6) if bounded else np.zeros(6)
    upper = lower + rng.uniform(0.1, 1, 6) if bounded else np.full(6, np.inf)
    eps = np.full(6, 1e-3) if tie else np.zeros(6)
    x, code = bvls_numpy(A, b, lower, upper, eps)
    assert code == LSQ_OK
    Aa = np.vstack([A, np.diag(np.sqrt(eps))])
    ba = np.concatenate([b, np.zeros(6)])
    ref = lsq_linear(Aa, ba, bounds=(lower, upper), method="bvls", tol=1e-14)
    f = lambda z: float(np.sum((Aa @ z - ba) ** 2))  # noqa: E731
    assert np.all(x >= lower) and np.all(x <= upper)
    assert f(x) <= f(ref.x) * (1 + 1e-12) + 1e-30


def test_zero_column_stays_at_its_lower_bound():
    """A column of zeros never enters: its variable stays at its lower bound."""
    A = np.eye(3, 6)
    A[:, 3] = 0.0
    x, code = bvls_numpy(A, np.array([1.0, -1.0, 2.0]), lower=np.full(6, 0.25))
    assert code == LSQ_OK and x[3] == 0.25


@DERANDOMISED
@given(case=cases())
def test_nnls_agrees_with_eomopt_nnls_through_daqp(case):
    """solve_batch('nnls') (eomopt's tie-break) agrees with ForceSolver('nnls', DAQP): residual and objective."""
    G, T, lower, upper = case
    res = solve_batch(G[None], T[None], formulation=get_formulation("nnls"), lower=lower, upper=upper)
    sol = ForceSolver("nnls", "qpsolvers:daqp").solve(ForceProblem(G=G, torque=T, lower=lower, upper=upper))
    assert res.status[0] == "optimal" and res.certified[0] and sol.ok
    Tn = np.linalg.norm(T)
    # the residual a set cannot deliver, relative to |T|
    assert np.linalg.norm(res.residual[0] - (G @ sol.forces - T)) <= 1e-9 * Tn
    assert abs(np.sqrt(res.objective[0]) - np.sqrt(sol.objective)) <= 1e-9 * Tn


def test_nnls_of_a_balanced_problem_is_the_least_norm_solution():
    """With T inside the cone the nnls (tie-break 1e-9) forces are the l2 forces to ~1e-9 relative."""
    G = geometry("kim2020", (10, 5, 0))[0]
    F = np.array([1e-4, 8e-4, 2e-4, 3e-4, 4e-4, 1e-4])
    T = G @ F
    nnls = solve_batch(G[None], T[None], formulation=get_formulation("nnls"))
    l2 = solve_batch(G[None], T[None], formulation="l2", fallback=None)
    np.testing.assert_allclose(nnls.forces[0], l2.forces[0], rtol=0, atol=1e-7 * np.abs(l2.forces[0]).max())


def test_nnls_tie_break_is_the_formulations_own():
    """The engine has no tie-break of its own: eomopt's nnls formulation supplies it, and a code without one is refused."""
    from eomopt.errors import InputError
    from eomopt.formulations.convex import Nnls

    assert get_formulation("nnls").kernel_params() == {"tie_break": Nnls.tie_break}
    with pytest.raises(InputError, match="tie_break"):
        solve_batch(np.zeros((1, 3, 6)), np.zeros((1, 3)), formulation="nnls")
