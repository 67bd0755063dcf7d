"""eomopt's own certificates: the dual bound and Farkas directions (eomopt.solvers.certificates)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.formulations.program import Program
from eomopt.checks import farkas_gap, support_function
from eomopt.solvers.certificates import dual_bound, farkas_certificate
from eomopt.solvers.reductions import Chain, DropFixed, Scale


def _scaled(formulation, problem):
    return Chain([DropFixed(), Scale()]).apply(get_formulation(formulation).program(problem))[0]


def _exact_l2(G, T, support):
    """l2 forces on a support where no bound binds: F_S = G_S⁺ T (computed here, not by eomopt)."""
    F = np.zeros(6)
    F[list(support)] = np.linalg.pinv(G[:, list(support)]) @ T
    return F


def test_dual_bound_closes_on_the_exact_l2_optimum(kim):
    """At the exact l2 optimum (a KKT point computed here) the duality gap is zero to rounding."""
    prob = force_problem(kim, motion="adduction", muscles="MR,SR,IR")
    F = _exact_l2(prob.G, prob.torque, (1, 2, 3))
    assert F[[1, 2, 3]].min() > 0
    scaled = _scaled("l2", prob)
    x = F[[1, 2, 3]] / (np.abs(prob.torque).max() / np.abs(prob.G[:, [1, 2, 3]]).max())
    assert dual_bound(scaled, x).gap <= 1e-12


def test_dual_bound_is_a_lower_bound_that_flags_a_point_eight_times_worse():
    """min ‖x‖² s.t. Σ x_i = 8, x >= 0 (n = 8): x = 8 e_1 is feasible with 8 f*; its gap is >= 7/8."""
    prog = Program(q=np.zeros(8), A=[np.ones(8)], b=[8.0], lower=np.zeros(8), R=np.sqrt(2) * np.eye(8))
    optimum = prog.objective(np.ones(8))
    bad = np.zeros(8)
    bad[0] = 8.0
    assert prog.objective(bad) == pytest.approx(8 * optimum)
    bound = dual_bound(prog, bad)
    assert bound.bound <= optimum * (1 + 1e-12) and bound.gap >= 7 / 8 - 1e-12


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_dual_bound_never_exceeds_the_optimum(seed):
    """Property: for random LPs and separable QPs, d(ν) <= f(x*) for the x* solved here by enumeration."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 5))
    a = rng.uniform(0.5, 2.0, n)
    p = rng.uniform(0.5, 2.0, n)
    prog = Program(q=rng.uniform(-1, 1, n), A=[a], b=[1.0], lower=np.zeros(n), R=np.diag(np.sqrt(p)))
    # the exact optimum of a separable QP with one equality row: bisection on ν
    lo, hi = -1e6, 1e6
    for _ in range(200):
        nu = 0.5 * (lo + hi)
        x = np.maximum(-(prog.q + a * nu) / p, 0.0)
        lo, hi = (nu, hi) if a @ x > 1.0 else (lo, nu)
    optimum = prog.objective(x)
    probe = np.abs(rng.normal(size=n))
    probe = probe / (a @ probe)
    assert dual_bound(prog, probe).bound <= optimum + 1e-9 * max(1, abs(optimum))
    assert dual_bound(prog, x).gap <= 1e-7


def test_farkas_certificate_proves_what_a_set_cannot_do(kim):
    """MR alone cannot elevate: y·T > h(y) is checked here with the formula h(y) = Σ max(ℓ c, u c)."""
    prob = force_problem(kim, motion="elevation", muscles="MR")
    cert = farkas_certificate(prob.G, prob.torque, prob.effective_lower, prob.effective_upper)
    assert cert is not None
    c = cert.y @ prob.G
    h = sum(max(lo * ci, hi * ci) if np.isfinite(hi) else (0.0 if ci <= 0 else np.inf)
            for ci, lo, hi in zip(c, prob.effective_lower, prob.effective_upper))
    assert cert.y @ prob.torque - h == pytest.approx(cert.gap_Nm, rel=1e-9) and cert.gap_Nm > 0
    assert abs(np.linalg.norm(cert.y) - 1) < 1e-12


def test_farkas_certificate_is_none_when_the_torque_is_reachable(kim):
    """All six muscles reach any torque: no certificate."""
    prob = force_problem(kim, motion="elevation")
    assert farkas_certificate(prob.G, prob.torque, prob.effective_lower, prob.effective_upper) is None


@pytest.mark.parametrize("exp", [-200, 0, 160])
def test_farkas_gap_scales_with_the_torque(kim, exp):
    """The certificate of SO+IR for depression scales with |T|: the direction is the same, the gap ×10^exp."""
    base = force_problem(kim, motion="depression", muscles="SO,IR")
    prob = force_problem(kim, torque=base.torque * 10.0**exp, muscles="SO,IR")
    ref = farkas_certificate(base.G, base.torque, base.effective_lower, base.effective_upper)
    cert = farkas_certificate(prob.G, prob.torque, prob.effective_lower, prob.effective_upper)
    assert np.allclose(cert.y, ref.y, atol=1e-12)
    assert cert.gap_Nm == pytest.approx(ref.gap_Nm * 10.0**exp, rel=1e-9)


def test_support_function_and_farkas_gap_agree_with_the_formula():
    """h(y) = Σ max(ℓ c, u c) with c = Gᵀy; +inf when a column with no upper bound has c > 0."""
    G = np.array([[1.0, -1.0], [0.0, 1.0], [0.0, 0.0]])
    lo, hi = np.array([0.0, 1.0]), np.array([2.0, 3.0])
    y = np.array([1.0, 0.0, 0.0])
    assert support_function(G, y, lo, hi) == pytest.approx(2.0 - 1.0)
    assert support_function(G, y, lo, np.array([np.inf, 3.0])) == np.inf
    assert farkas_gap(G, np.array([5.0, 0.0, 0.0]), y, lo, hi) == pytest.approx(4.0)
    assert farkas_gap(G, np.array([5.0, 0.0, 0.0]), np.zeros(3), lo, hi) == -np.inf


def test_farkas_bound_of_a_ray_is_the_distance_to_it(kim):
    """MR alone cannot elevate: the proven lower bound is the distance from T to the ray {F g_MR, F >= 0}
    (computed here in closed form) to 1e-4, not a loose fraction of it."""
    from eomopt.formulations.problem import force_problem

    prob = force_problem(kim, motion="elevation", muscles="MR")
    g, T = prob.G[:, 1], prob.torque
    distance = np.linalg.norm(T - max(g @ T, 0.0) / (g @ g) * g)
    cert = farkas_certificate(prob.G, T, prob.effective_lower, prob.effective_upper)
    assert cert is not None and distance * (1 - 1e-4) <= cert.gap_Nm <= distance


def test_farkas_gap_rejects_directions_that_do_not_separate(kim):
    """A T inside the box's image: every y (random, ±T, ±a column) gets y·T − h(y) <= 0, h from the 64 corners."""
    prob = force_problem(kim, motion="elevation", hill=True)
    G, lower, upper = prob.G, prob.lower, prob.upper
    assert np.all(np.isfinite(upper))
    T = G @ (lower + 0.3 * (upper - lower))  # reached inside the box: no y separates it
    corners = np.array([[upper[i] if (c >> i) & 1 else lower[i] for i in range(6)] for c in range(64)])
    rng = np.random.default_rng(5)
    directions = [*rng.standard_normal((20, 3)), T, -T, G[:, 0], -G[:, 2]]
    for y in directions:
        h = float(np.max(corners @ (G.T @ y)))  # support function of G·B at y, by enumeration
        expected = (y @ T - h) / np.linalg.norm(y)
        got = farkas_gap(G, T, y, lower, upper)
        assert expected < 0 and got < 0
        assert got == pytest.approx(expected, rel=1e-9, abs=1e-12 * abs(h))
    far = G @ upper + G[:, 0]  # and a separating y is accepted by its gap
    y = far - G @ np.clip(np.linalg.lstsq(G, far, rcond=None)[0], lower, upper)
    h = float(np.max(corners @ (G.T @ y)))
    if y @ far > h:
        assert farkas_gap(G, far, y, lower, upper) == pytest.approx((y @ far - h) / np.linalg.norm(y), rel=1e-9)
