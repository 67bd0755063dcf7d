"""Reductions of programs: DropFixed and Scale, apply and invert (eomopt.solvers.reductions)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.errors import InputError
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.formulations.program import Program
from eomopt.solvers.raw import Duals, RawResult
from eomopt.solvers.reductions import Chain, DropFixed, Scale

SEEDS = st.integers(0, 2**32 - 1)


def random_program(rng, *, n=None, m=None, fixed=True, scale_exp=0, ineq=True) -> Program:
    """A random convex program with some fixed variables, data of magnitude 10**scale_exp."""
    n = n or int(rng.integers(2, 7))
    m = int(rng.integers(0, min(n, 3) + 1)) if m is None else m
    s = 10.0 ** scale_exp
    lower = rng.uniform(0, 1, n) * s
    upper = np.where(rng.random(n) < 0.5, np.inf, lower + rng.uniform(0.1, 2, n) * s)
    if fixed:
        pinned = rng.random(n) < 0.3
        upper = np.where(pinned, lower, upper)
    p = int(rng.integers(0, 3)) if ineq else 0
    R = np.diag(rng.uniform(0.5, 2, n)) if rng.random() < 0.5 else rng.normal(size=(n + 1, n))
    return Program(q=rng.normal(size=n) * 1e-2, A=rng.normal(size=(m, n)) * 1e-2, b=rng.normal(size=m) * s * 1e-2,
                   lower=lower, upper=upper, R=R, r=rng.normal(size=R.shape[0]) * s, C=rng.normal(size=(p, n)),
                   d=rng.normal(size=p) * s, constant=float(rng.normal()))


def _point(rng, prog):
    """A point inside the bounds of a program."""
    hi = np.where(np.isfinite(prog.upper), prog.upper, prog.lower + 1.0 + np.abs(prog.lower))
    return prog.lower + rng.random(prog.n) * (hi - prog.lower)


@settings(max_examples=60, deadline=None)
@given(SEEDS)
def test_drop_fixed_round_trip_keeps_objective_and_constraints(seed):
    """Property: x' of the reduced program, inverted, has the same objective and constraint values."""
    rng = np.random.default_rng(seed)
    prog = random_program(rng)
    reduced, inv = DropFixed().apply(prog)
    assert not (reduced.lower == reduced.upper).any()
    xr = _point(rng, reduced)
    x = DropFixed().invert(RawResult(xr, "optimal"), inv).x
    assert np.array_equal(x[prog.fixed], prog.lower[prog.fixed])
    assert prog.objective(x) == pytest.approx(reduced.objective(xr), rel=1e-12, abs=1e-12)
    assert np.allclose(prog.A @ x - prog.b, reduced.A @ xr - reduced.b, rtol=1e-12, atol=1e-14)
    rows = prog.C @ x - prog.d
    kept = inv.kept_ineq if inv is not None else np.ones(prog.n_ineq, bool)
    assert np.allclose(rows[kept], reduced.C @ xr - reduced.d, rtol=1e-12, atol=1e-12)
    assert np.all(rows[~kept] <= 1e-12 * (1 + np.abs(prog.d).max(initial=0)))  # dropped rows always hold


@settings(max_examples=60, deadline=None)
@given(SEEDS, st.integers(-200, 150))
def test_scale_round_trip_at_any_magnitude(seed, exp):
    """Property: D x̂ of the scaled program has o_s times its objective and t_s times its residual, at 10^exp."""
    rng = np.random.default_rng(seed)
    prog = random_program(rng, fixed=False, scale_exp=exp)
    scaled, inv = Scale().apply(prog)
    for name in ("A", "b", "R", "r", "q", "C", "d"):
        assert np.all(np.isfinite(getattr(scaled, name)))
    xs = _point(rng, scaled)
    x = Scale().invert(RawResult(xs, "optimal"), inv).x
    assert inv.objective(scaled.objective(xs)) == pytest.approx(prog.objective(x), rel=1e-9)
    assert np.allclose((prog.A @ x - prog.b) / inv.eq_scale, scaled.A @ xs - scaled.b, rtol=1e-9, atol=1e-12)
    assert np.allclose(x, xs * inv.D, rtol=1e-15)
    assert np.all((x >= prog.lower * (1 - 1e-12)) | np.isclose(x, prog.lower, rtol=1e-12))


@settings(max_examples=40, deadline=None)
@given(SEEDS)
def test_inverted_duals_keep_stationarity(seed):
    """Property: multipliers that make the scaled program stationary make the original one stationary."""
    rng = np.random.default_rng(seed)
    prog = random_program(rng, fixed=False, scale_exp=int(rng.integers(-50, 50)))
    chain = Chain([DropFixed(), Scale()])
    scaled, inv = chain.apply(prog)
    xs = _point(rng, scaled)
    nu, lam = rng.normal(size=scaled.n_eq), np.abs(rng.normal(size=scaled.n_ineq))
    kappa = -(scaled.gradient(xs) + scaled.A.T @ nu + scaled.C.T @ lam)
    out = chain.invert(RawResult(xs, "optimal", duals=Duals(nu, lam, kappa)), inv)
    residual = prog.gradient(out.x) + prog.A.T @ out.duals.eq + prog.C.T @ out.duals.ineq + out.duals.bound
    size = np.abs(prog.gradient(out.x)).max() + np.abs(out.duals.bound).max() + np.abs(prog.A.T @ out.duals.eq).max(
        initial=0) + np.abs(prog.C.T @ out.duals.ineq).max(initial=0)
    assert np.abs(residual).max() <= 1e-9 * size


@pytest.mark.parametrize("exp", [-200, -20, 0, 20, 160])
def test_scaled_l2_program_does_not_depend_on_the_torque_magnitude(kim, exp):
    """The scaled program of l2 for T·10^exp is the one for T (to rounding): checks are scale-invariant."""
    base = force_problem(kim, motion="adduction")
    ref, _ = Scale().apply(get_formulation("l2").program(base))
    prob = force_problem(kim, torque=base.torque * 10.0**exp)
    scaled, inv = Scale().apply(get_formulation("l2").program(prob))
    for name in ("A", "b", "R", "q", "lower"):
        assert np.allclose(getattr(scaled, name), getattr(ref, name), rtol=1e-13, atol=0), name
    assert inv.force == pytest.approx(float(np.abs(prob.torque).max() / np.abs(prob.G).max()), rel=1e-14)


def test_drop_fixed_removes_inactive_muscles_and_empty_rows(kim):
    """An inactive muscle's force and binary disappear, and so do the coupling row and R row left empty."""
    prob = force_problem(kim, motion="adduction", muscles="MR,SR,IR")
    prog = get_formulation("cardinality").program(prob)
    reduced, _ = DropFixed().apply(prog)
    assert reduced.labels == ("F_MR", "F_SR", "F_IR", "z_MR", "z_SR", "z_IR")
    assert reduced.n_ineq == 3 + 1 and reduced.R.shape == (3, 6)


def test_magnitudes_beyond_double_precision_are_refused():
    """A program whose force scale is not a normal double is refused with an InputError."""
    prog = Program(q=np.zeros(2), A=[[1.0, 1.0]], b=[1e-320], lower=[0.0, 0.0], R=np.eye(2))
    with pytest.raises(InputError, match="outside the range of double precision"):
        Scale().apply(prog)


def test_drop_fixed_without_fixed_variables_is_the_identity():
    """No fixed variable: the same program comes back and invert passes results through."""
    prog = random_program(np.random.default_rng(1), fixed=False)
    out, inv = DropFixed().apply(prog)
    raw = RawResult(np.ones(prog.n), "optimal")
    assert out is prog and DropFixed().invert(raw, inv) is raw
