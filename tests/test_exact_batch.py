"""Tests of eomopt.exact.batch: the public API, its error paths, solve_one and threads."""

from __future__ import annotations

import numpy as np
import pytest
from exact_cases import TORQUE_NM, geometry

from eomopt.errors import InputError
from eomopt.exact import FORMULATIONS, STATUS_NAMES, BatchResult, solve_batch, solve_one
from eomopt.formulations import get_formulation


def _G(n=4):
    rng = np.random.default_rng(3)
    return np.stack([geometry("kim2020", (y, p, 0))[0] for y, p in rng.uniform(-20, 20, (n, 2))])


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_every_formulation_returns_certified_arrays(formulation):
    """Each formulation gives (N, 6) forces, statuses from eomopt's vocabulary and certificates."""
    G = _G()
    T = np.tile([0.0, 0.0, TORQUE_NM], (4, 1))
    res = solve_batch(G, T, formulation=get_formulation(formulation))
    assert res.forces.shape == (4, 6) and res.multipliers.shape == (4, 3) and len(res) == 4
    assert set(res.status) <= set(STATUS_NAMES)
    assert res.ok.all() and res.certified.all()
    np.testing.assert_allclose(res.residual, np.einsum("nij,nj->ni", G, res.forces) - T, atol=1e-20)


def test_rows_broadcast():
    """A (3,) torque and (6,) bounds apply to every case."""
    G = _G()
    a = solve_batch(G, [0.0, 0.0, TORQUE_NM], upper=np.full(6, 1.0), fallback=None)
    b = solve_batch(G, np.tile([0.0, 0.0, TORQUE_NM], (4, 1)), upper=np.ones((4, 6)), fallback=None)
    np.testing.assert_array_equal(a.forces, b.forces)


def test_empty_batch():
    """N = 0 gives empty arrays."""
    res = solve_batch(np.zeros((0, 3, 6)), np.zeros((0, 3)))
    assert len(res) == 0 and res.forces.shape == (0, 6)


def test_multipliers_are_the_sensitivity_of_the_objective():
    """λ = ∂f*/∂T: a small torque change moves the l2 objective by λ·δT (N/m for l2)."""
    G = _G(1)
    T = np.array([[2e-6, -3e-6, TORQUE_NM]])
    res = solve_batch(G, T, fallback=None)
    d = np.array([[1e-3, -2e-3, 1.5e-3]]) * TORQUE_NM * 1e-3
    res2 = solve_batch(G, T + d, fallback=None)
    assert abs((res2.objective[0] - res.objective[0]) - res.multipliers[0] @ d[0]) <= 1e-3 * abs(
        res.multipliers[0] @ d[0])


def test_solve_one_equals_a_batch_of_one():
    """solve_one gives the batch's row as a one-row BatchResult: every field equal."""
    G = _G(1)
    T = np.array([1e-6, 2e-6, TORQUE_NM])
    one = solve_one(G[0], T, formulation="elastic", rho=1e-4)
    batch = solve_batch(G, T[None], formulation="elastic", rho=1e-4)
    assert isinstance(one, BatchResult) and len(one) == 1
    for name in ("forces", "status", "certified", "objective", "multipliers", "primal_residual_rel",
                 "bound_violation", "dual_infeasibility", "complementarity", "gap", "farkas", "farkas_gap",
                 "residual", "steps", "method"):
        np.testing.assert_array_equal(getattr(one, name), getattr(batch, name), err_msg=name)
    assert one.messages == batch.messages


def test_threads_give_identical_answers():
    """Two threads and one give bit-identical results on a batch above the parallel threshold."""
    rng = np.random.default_rng(0)
    n = 5000
    G = _G(8)[rng.integers(0, 8, n)]
    T = rng.normal(size=(n, 3)) * TORQUE_NM
    a = solve_batch(G, T, threads=1, fallback=None)
    b = solve_batch(G, T, threads=2, fallback=None)
    np.testing.assert_array_equal(a.forces, b.forces)
    np.testing.assert_array_equal(a.status, b.status)


# --- error paths ----------------------------------------------------------------------------
@pytest.mark.parametrize("G,T,match", [
    (np.zeros((2, 6)), np.zeros((2, 3)), "shape"),
    (np.zeros((2, 3, 5)), np.zeros((2, 3)), "shape"),
    (np.zeros((2, 3, 6)), np.zeros((3, 3)), "torque must have shape"),
    ("abc", np.zeros(3), "real floating-point or integer numbers, got a string"),
])
def test_bad_shapes_are_refused(G, T, match):
    """Wrong shapes raise InputError naming the argument."""
    with pytest.raises(InputError, match=match):
        solve_batch(G, T)


@pytest.mark.parametrize("field", ["G", "torque"])
def test_nan_input_is_refused_naming_the_case(field):
    """NaN in G or the torque raises InputError naming the argument and the case."""
    G = _G(3)
    T = np.zeros((3, 3))
    if field == "G":
        G[2, 1, 1] = np.nan
    else:
        T[2, 0] = np.nan
    with pytest.raises(InputError, match=f"{field} must be finite; case 2"):
        solve_batch(G, T)


@pytest.mark.parametrize("kwargs,match", [
    (dict(lower=-np.ones(6)), "lower bounds"),
    (dict(lower=np.full(6, np.nan)), "lower bounds"),
    (dict(upper=np.full(6, -1.0)), "upper bounds"),
    (dict(upper=np.full(6, np.nan)), "upper bounds"),
    (dict(active=np.zeros(6, bool)), "at least one muscle"),
    (dict(formulation="activation", f0=np.zeros(6)), "f0 must be positive"),
    (dict(formulation="l1", weights=-np.ones(6)), "weights must be positive"),
    (dict(formulation="elastic", rho=-1.0), "rho must be"),
    (dict(formulation="elastic", rho=np.nan), "rho must be"),
    (dict(formulation="pinv"), "solves formulations"),
    (dict(formulation=get_formulation("pinv")), "has no exact kernel"),
    (dict(formulation="elastic"), "needs rho"),
    (dict(formulation="nnls"), "needs tie_break"),
    (dict(formulation="nnls", tie_break=0.0), "needs tie_break"),
    (dict(fallback="clarabel"), "calls no other solver"),
    (dict(upper=np.ones(5)), r"upper must have shape"),
])
def test_bad_parameters_are_refused(kwargs, match):
    """Bad bounds, masks, weights, ρ or formulation raise InputError with a clear message."""
    with pytest.raises(InputError, match=match):
        solve_batch(_G(2), np.zeros((2, 3)), **kwargs)


def test_solve_one_refuses_batch_shapes():
    """solve_one wants one (3, 6) matrix and one (3,) torque."""
    with pytest.raises(InputError, match=r"\(3, 6\)"):
        solve_one(_G(2), np.zeros(3))
    with pytest.raises(InputError, match=r"\(3,\)"):
        solve_one(_G(1)[0], np.zeros((1, 3)))


def test_unrepresentable_scale_is_an_error_not_a_wrong_answer():
    """Force scales 2^1200 apart (a tiny torque on a huge moment arm): status error with a message."""
    G = _G(1)
    G[0, :, 0] *= 1e300
    G[0, :, 1] *= 1e-300
    res = solve_batch(G, np.array([[0.0, 0.0, TORQUE_NM]]), fallback=None)
    assert res.status[0] == "error" and 0 in res.messages and np.isnan(res.forces[0]).all()


def test_a_shared_row_gives_the_bytes_of_the_tiled_array():
    """Bounds, mask, f0, weights and ρ given once for all cases (kept as one row) answer as the (N, 6) copies do."""
    from exact_cases import model

    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.paths import muscle_geometry

    n = 6
    G = _G(n)
    T = np.tile([0.0, 2e-6, TORQUE_NM], (n, 1))
    hb = hill_bounds(model("kim2020"), lengths=muscle_geometry(model("kim2020"), (5.0, -3.0, 0.0)).lengths)
    row = dict(lower=hb.lower, upper=hb.upper, active=np.array([1, 1, 1, 1, 0, 1], bool),
               f0=np.linspace(1, 2, 6), weights=np.linspace(2, 1, 6))
    for formulation, extra in (("l2", {}), ("activation", {}), ("elastic", {"rho": 1e-3}), ("l1", {})):
        shared = solve_batch(G, T, formulation=formulation, **row, **extra)
        tiled = solve_batch(G, T, formulation=formulation, **{k: np.tile(v, (n, 1)) for k, v in row.items()},
                            **{k: np.full(n, v) for k, v in extra.items()})
        for name in ("forces", "objective", "multipliers", "gap", "residual", "steps"):
            assert getattr(shared, name).tobytes() == getattr(tiled, name).tobytes(), (formulation, name)
        assert list(shared.status) == list(tiled.status)


def test_kernel_magnitude_rule_is_that_of_validate():
    """The kernel's per-case magnitude rule flags exactly the cases validate.out_of_range words, with its limits."""
    from eomopt.exact import drivers, validate

    assert drivers.TINY == validate.TINY and drivers.HUGE == validate.HUGE
    rng = np.random.default_rng(5)
    n = 400
    G = _G(1)[0] * np.exp2(rng.integers(-1060, 960, (n, 1, 1))) * np.exp2(rng.integers(-40, 40, (n, 1, 6)))
    T = rng.normal(size=(n, 3)) * np.exp2(rng.integers(-1100, 1000, (n, 1)))
    T[::7] = 0.0
    lower = np.where(rng.random((n, 6)) < 0.3, rng.uniform(0, 1, (n, 6)) * np.exp2(rng.integers(-1100, 1000, (n, 6))),
                     0.0)
    G[3, :, 2] = 0.0
    G[4] = 0.0
    expected = validate.out_of_range(G, T, lower)
    with np.errstate(all="ignore"):
        got = [c for c in range(n) if drivers.outside_range.py_func(c, G, T, lower)]
    assert got == sorted(expected) and 0 < len(got) < n


def test_solve_one_applies_the_magnitude_rule_as_solve_batch():
    """A subnormal torque is status error with the same message in solve_one as in solve_batch."""
    G = _G(1)
    T = np.array([[0.0, 0.0, 5e-324]])
    batch, one = solve_batch(G, T), solve_one(G[0], T[0])
    assert list(one.status) == list(batch.status) == ["error"] and one.messages == batch.messages
    assert "outside the range of double precision" in one.messages[0] and np.isnan(one.forces).all()


@pytest.mark.parametrize("kwargs,match", [
    (dict(G=np.full((3, 6), np.nan)), "G must be finite"),
    (dict(torque=np.array([np.inf, 0, 0])), "torque must be finite"),
    (dict(lower=-np.ones(6)), "lower bounds"),
    (dict(upper=np.full(6, -1.0)), "upper bounds"),
    (dict(active=np.zeros(6, bool)), "at least one muscle"),
    (dict(f0=np.zeros(6)), "f0 must be positive"),
    (dict(weights=np.full(6, np.nan)), "weights must be positive"),
    (dict(rho=-1.0), "rho must be"),
    (dict(lower=np.zeros(5)), r"lower must have shape \(6,\)"),
    (dict(formulation="fewest-muscles"), "solves formulations"),
    (dict(formulation="nnls"), "needs tie_break"),
    (dict(fallback="clarabel"), "calls no other solver"),
])
def test_solve_one_error_paths(kwargs, match):
    """solve_one refuses bad input with the same InputError messages as solve_batch."""
    args = dict(G=_G(1)[0], torque=np.array([0.0, 0.0, TORQUE_NM]))
    args.update(kwargs)
    G, T = args.pop("G"), args.pop("torque")
    with pytest.raises(InputError, match=match):
        solve_one(G, T, **args)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_solve_one_matches_batch_for_every_formulation(formulation):
    """solve_one's packed path gives the batch row bit for bit, for each formulation and with bounds."""
    G = _G(1)
    T = np.array([1e-6, -2e-6, TORQUE_NM])
    kw = dict(lower=np.full(6, 1e-4), upper=np.full(6, 0.5), f0=np.linspace(0.5, 1.5, 6), weights=np.arange(1, 7.0))
    one = solve_one(G[0], T, formulation=get_formulation(formulation), **kw)
    batch = solve_batch(G, T[None], formulation=get_formulation(formulation), **kw)
    np.testing.assert_array_equal(one.forces, batch.forces)
    np.testing.assert_array_equal(one.multipliers, batch.multipliers)
    assert one.status[0] == batch.status[0] and one.objective[0] == batch.objective[0]


def _fuzz_batch(seed=11, n=1500):
    """Random anatomies × orientations × column strengths, torques at 10^±150, Hill bounds, subsets, zero
    columns and zero torques (as tests/exact_cases, made harder)."""
    from exact_cases import ANATOMIES, model

    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.paths import muscle_geometry
    rng = np.random.default_rng(seed)
    G, T = np.empty((n, 3, 6)), np.empty((n, 3))
    lo, up, act = np.zeros((n, 6)), np.full((n, 6), np.inf), np.ones((n, 6), bool)
    for c in range(n):
        m = model(ANATOMIES[c % 3])
        geom = muscle_geometry(m, (rng.uniform(-35, 35), rng.uniform(-35, 35), rng.uniform(-10, 10)))
        G[c] = geom.G * np.exp(rng.normal(0, 0.5, 6))
        d = rng.normal(size=3)
        T[c] = d / np.linalg.norm(d) * TORQUE_NM * rng.uniform(0.1, 5)
        if c % 7 == 0:
            T[c] *= 10.0 ** rng.uniform(-150, 150)
        if c % 3 == 1:
            hb = hill_bounds(m, lengths=geom.lengths)
            lo[c], up[c] = hb.lower, hb.upper
        if c % 5 == 0:
            act[c] = rng.random(6) < 0.6
            act[c, rng.integers(6)] = True
        if c % 11 == 0:
            T[c] = 0.0
        if c % 13 == 0:
            G[c, :, rng.integers(6)] = 0.0
    return G, T, lo, up, act


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_fuzz_every_case_is_certified_optimal_or_proven_infeasible(formulation):
    """On 1,500 hard random cases the engine alone (no fallback) never fails: each answer is certified
    optimal (forces in the box, G F = T to 1e-12) or infeasible with a certificate rechecked here."""
    from exact_cases import farkas_holds

    G, T, lo, up, act = _fuzz_batch()
    res = solve_batch(G, T, formulation=get_formulation(formulation), lower=lo, upper=up, active=act, rho=3e-4)
    assert set(res.status) <= {"optimal", "infeasible"}
    assert res.certified.all()
    for c in np.flatnonzero(res.status == "infeasible"):
        assert formulation != "nnls"
        assert farkas_holds(G[c], T[c], res.farkas[c], lo[c], up[c], act[c]), c
    opt = res.status == "optimal"
    F = res.forces[opt]
    assert np.all(F >= np.where(act[opt], lo[opt], 0.0) * (1 - 1e-15)) and np.all(F[~act[opt]] == 0)
    if formulation != "nnls":
        scale = np.maximum(np.abs(T[opt]).max(axis=1), np.einsum("nk,nk->n", np.linalg.norm(G[opt], axis=1), np.abs(F)))
        resid = np.abs(np.einsum("nij,nj->ni", G[opt], F) - T[opt]).max(axis=1)
        assert np.all(resid <= 1e-12 * scale)


def test_a_formulation_object_supplies_its_own_parameters():
    """An object with kernel and kernel_params() is solved with its parameters: elastic ρ, the nnls tie-break."""
    G = _G(1)
    T = np.array([[1e-6, 2e-6, TORQUE_NM]])
    by_object = solve_batch(G, T, formulation=get_formulation("elastic", rho=2e-4))
    by_code = solve_batch(G, T, formulation="elastic", rho=2e-4)
    np.testing.assert_array_equal(by_object.forces, by_code.forces)
    nnls = get_formulation("nnls")
    np.testing.assert_array_equal(solve_batch(G, T, formulation=nnls).forces,
                                  solve_batch(G, T, formulation="nnls", tie_break=nnls.tie_break).forces)


def test_a_cache_that_cannot_be_written_still_solves():
    """parallel.call: a kernel whose first call raises OSError (numba's cache save, after the compile) is called again."""
    from eomopt.exact.parallel import call, run_chunks

    calls = []

    def kernel(*args):
        calls.append(args)
        if len(calls) == 1:
            raise OSError(27, "File too large")
        return "ran"

    assert call(kernel, 1, 2) == "ran" and calls == [(1, 2), (1, 2)]
    calls.clear()
    run_chunks(kernel, 3, ("x",), threads=1)
    assert calls == [(0, 3, "x"), (0, 3, "x")]
