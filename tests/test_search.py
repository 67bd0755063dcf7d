"""Tests of eomopt.analysis.search and ``eomopt search``: enumeration, certificates, margins.

Behaviour shared by the two engines (``exact``, the default, and ``lp``) is tested on both.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from eomopt.analysis import search as search_mod
from eomopt.analysis.search import (
    SEARCH_COLUMNS,
    SubsetSearcher,
    offaxis_rotation,
    search_subsets,
    verify_certificate,
)
from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model import load_problem
from eomopt.model.muscles import MUSCLES
from eomopt.solvers.engine import ForceSolver

BUNDLED = ("kim2020", "seekid", "volkmann")
ENGINES = ("exact", "lp")
CASES = [(p, m) for p in BUNDLED for m in MOTIONS]
ISSUE_COLUMNS = ["problem", "motion", "yaw_deg", "pitch_deg", "roll_deg", "muscles", "size", "balanced", "minimal",
                 "cost_l2", "cost_l1", "margin", "residual_Nm", "offaxis_deg", *[f"force_{m}_N" for m in MUSCLES]]

_MODELS: dict = {}
_RESULTS: dict = {}


def _model(name):
    if name not in _MODELS:
        _MODELS[name] = load_problem(name)
    return _MODELS[name]


def _result(name, motion, hill=False, orientation=None, engine="exact"):
    key = (name, motion, hill, None if orientation is None else tuple(orientation), engine)
    if key not in _RESULTS:
        _RESULTS[key] = search_subsets(_model(name), motion=motion, hill=hill, orientation=orientation, engine=engine)
    return _RESULTS[key]


def _farkas_ok(G, T, y, subset) -> bool:
    """Independent Farkas check: y·T > 0 and y·g_i <= 0 for every i in S."""
    return bool(y @ T > 0 and all(y @ G[:, i] <= 0 for i in subset))


# --- enumeration against the mixed-integer formulations ---------------------------------
@pytest.mark.parametrize("problem,motion", CASES)
def test_enumeration_miqp_milp_agree(problem, motion):
    """SCIP's cardinality MIQP (k = 1, 2, ...) is first feasible at the enumeration's minimal size, with one of
    its minimal sets and the cheapest l2 cost among them; HiGHS's fewest-muscles MILP picks a minimal set."""
    from eomopt.formulations import get_formulation
    from eomopt.solvers.engine import ForceSolver

    res = _result(problem, motion)
    base, minimal = res.problem_data, {s.subset for s in res.minimal_sets()}
    k, sol = next((k, sol) for k in range(1, 7)
                  if (sol := ForceSolver(get_formulation("cardinality", k=k), "scip").solve(base)).ok)
    assert k == res.min_size() and tuple(sol.support) in minimal
    cheapest = min(s.cost_l2 for s in res.subsets if s.balanced and s.size <= k)
    assert sol.objective == pytest.approx(cheapest, rel=1e-6)
    milp = ForceSolver("fewest-muscles", "highs").solve(base)
    assert milp.ok and tuple(milp.support) in minimal


def test_every_motion_needs_three_muscles_everywhere():
    """No bundled anatomy balances a primitive motion with fewer than three muscles (model finding)."""
    sizes = {(p, m): _result(p, m).min_size() for p, m in CASES}
    assert all(k is not None and k >= 3 for k in sizes.values()), sizes


# --- certificates -------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("problem,motion", CASES)
def test_every_certificate_checks_independently(problem, motion, engine):
    """Every unbalanced set's certificate passes a plain Farkas check against G recomputed here."""
    res = _result(problem, motion, engine=engine)
    G = muscle_geometry(_model(problem)).G
    T = res.torque
    unbalanced = [s for s in res.subsets if not s.balanced]
    assert unbalanced
    for s in unbalanced:
        assert s.certificate_ok and s.status == "ok", (s.label, s.message)
        assert _farkas_ok(G, T, s.certificate, s.subset), s.label


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("problem", BUNDLED)
def test_certificate_gap_bounds_the_nnls_residual(problem, engine):
    """The certificate gap is a lower bound on the residual the nnls forces leave."""
    for motion in MOTIONS:
        for s in _result(problem, motion, engine=engine).subsets:
            if not s.balanced:
                assert 0 < s.certificate_gap_Nm <= np.linalg.norm(s.residual_Nm) * (1 + 1e-6), s.label


@pytest.mark.parametrize("engine", ENGINES)
def test_hill_certificates_check_independently(engine):
    """With Hill bounds (passive forces off primary position) each certificate satisfies y·T > h_S(y)."""
    orientation = (20.0, 15.0, 0.0)
    res = _result("kim2020", "abduction", hill=True, orientation=orientation, engine=engine)
    base = res.problem_data
    assert np.any(base.lower > 0), "expected passive (lower) bounds at this orientation"
    G = muscle_geometry(_model("kim2020"), Orientation.from_fick(*orientation)).G
    for s in (s for s in res.subsets if not s.balanced):
        y, idx = s.certificate, list(s.subset)
        c = y @ G[:, idx]
        h = float(np.sum(np.maximum(base.lower[idx] * c, base.upper[idx] * c)))
        assert y @ base.torque > h, s.label


@pytest.mark.parametrize("engine", ENGINES)
def test_balanced_set_never_gets_a_certificate(engine):
    """A set made balanced on purpose (T = G F with F > 0 on it) is balanced and carries no certificate."""
    model = _model("kim2020")
    G = muscle_geometry(model).G
    subset = (1, 3, 4)  # MR, IR, SO
    forces = np.zeros(6)
    forces[list(subset)] = [0.3e-3, 1.0e-3, 1.2e-3]
    res = search_subsets(model, torque=G @ forces, subsets=[subset], engine=engine)
    row = res.subsets[0]
    assert row.balanced and row.certificate is None and not row.certificate_ok
    assert np.isnan(row.certificate_gap_Nm)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_no_direction_certifies_a_balanced_set(y):
    """No vector y passes the Farkas check for a set that balances T (so none can be emitted)."""
    y = np.array(y)
    assume(np.linalg.norm(y) > 1e-6)
    model = _model("kim2020")
    G = muscle_geometry(model).G
    forces = np.array([0, 0.3e-3, 0, 1.0e-3, 1.2e-3, 0])
    ok, _ = verify_certificate(G, G @ forces, y, (1, 3, 4))
    assert not ok
    assert not _farkas_ok(G, G @ forces, y, (1, 3, 4))


# --- balance, minimality, margins --------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("problem", BUNDLED)
def test_minimal_sets_have_no_balanced_proper_subset(problem, engine):
    """Minimal sets are balanced, and none of their proper subsets is."""
    for motion in MOTIONS:
        res = _result(problem, motion, engine=engine)
        balanced = {s.subset for s in res.balanced_sets()}
        for s in res.minimal_sets():
            assert s.balanced
            assert not any(set(o) < set(s.subset) for o in balanced)


@pytest.mark.parametrize("engine", ENGINES)
def test_supersets_of_balanced_sets_balance_without_bounds(engine):
    """Without Hill bounds balance is monotone: every superset of a balanced set balances."""
    res = _result("kim2020", "depression", engine=engine)
    balanced = {s.subset for s in res.balanced_sets()}
    for s in res.subsets:
        if any(set(b) <= set(s.subset) for b in balanced):
            assert s.balanced, s.label


@pytest.mark.parametrize("engine", ENGINES)
def test_balanced_forces_reach_the_torque(engine):
    """The l2 and l1 forces of every balanced set are >= 0, supported on it, and give G F = T."""
    res = _result("seekid", "intorsion", engine=engine)
    for s in res.balanced_sets():
        for sol in (s.l2, s.l1):
            assert sol.ok
            outside = [i for i in range(6) if i not in s.subset]
            assert np.all(sol.forces >= -1e-8 * np.max(sol.forces)) and np.all(sol.forces[outside] == 0)
            assert np.linalg.norm(res.G @ sol.forces - res.torque) <= 1e-6 * np.linalg.norm(res.torque)
        assert s.cost_l1 <= np.sum(s.l2.forces) * (1 + 1e-7)


@pytest.mark.parametrize("engine", ENGINES)
def test_margin_of_a_triple_is_the_weighted_force_share(engine):
    """For a 3-muscle set the torque margin equals min_i F_i / |row_i(G_S^-1)| / |T|."""
    res = _result("volkmann", "elevation", engine=engine)
    for s in (s for s in res.minimal_sets() if s.size == 3):
        GS = res.G[:, list(s.subset)]
        inv = np.linalg.inv(GS)
        expected = np.min((inv @ res.torque) / np.linalg.norm(inv, axis=1)) / np.linalg.norm(res.torque)
        assert s.margin == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("engine", ENGINES)
def test_arm_margin_is_not_beaten_by_sampled_directions(engine):
    """No sampled unit y with y·T >= 0 has max_i y·ĝ_i below the computed moment-arm margin."""
    res = _result("kim2020", "adduction", engine=engine)
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(20000, 3))
    Y /= np.linalg.norm(Y, axis=1)[:, None]
    Y = Y[Y @ res.torque >= 0]
    for s in res.balanced_sets():
        U = res.G[:, list(s.subset)] / np.linalg.norm(res.G[:, list(s.subset)], axis=0)
        assert np.min(np.max(Y @ U, axis=1)) >= s.margin_arms - 1e-12
        assert 0 <= s.margin_arms <= 1


def _robust_cases() -> list:
    """(problem, motion, subset, margin) of every balanced set with margin_arms >= 0.05 (searched on first use)."""
    return [(p, m, s.subset, s.margin_arms) for p in BUNDLED for m in MOTIONS
            for s in _result(p, m).balanced_sets() if s.margin_arms >= 0.05]


# deferred: the 18 searches run when the test runs, not when pytest collects the module
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.deferred(lambda: st.sampled_from(_robust_cases())), st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_large_margin_sets_survive_small_rotations(case, angles):
    """A set with moment-arm margin >= 0.05 at primary position still balances after a rotation of <= 0.5° per Fick angle."""
    problem, motion, subset, margin = case
    model = _model(problem)
    orientation = Orientation.from_fick(*angles)
    G0, G1 = muscle_geometry(model).G, muscle_geometry(model, orientation).G
    idx = list(subset)
    eps = np.max(np.linalg.norm(G1[:, idx] - G0[:, idx], axis=0) / np.linalg.norm(G0[:, idx], axis=0))
    assert eps < margin  # the premise: a 0.5° rotation moves no column by 5%
    moved = search_subsets(model, motion=motion, orientation=orientation, subsets=[subset])
    assert moved.subsets[0].balanced


# --- residuals, rows, speed, failures ------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_offaxis_rotation_formula_and_sign(engine):
    """SO+IR leaves a residual whose off-axis part turns the eye by |r_perp| t²/(2I), clockwise about z (kim2020)."""
    res = _result("kim2020", "depression", engine=engine)
    s = res.get("SO+IR")
    r = res.G @ s.nnls.forces - res.torque
    that = res.torque / np.linalg.norm(res.torque)
    r_perp = r - (r @ that) * that
    expected = np.degrees(r_perp * 0.1**2 / (2 * _model("kim2020").inertia))
    np.testing.assert_allclose(s.offaxis_deg, expected, rtol=1e-12, atol=1e-15)
    assert s.offaxis_deg[2] < 0 and s.offaxis_deg[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(offaxis_rotation(r, res.torque, _model("kim2020").inertia), expected)


@pytest.mark.parametrize("engine", ENGINES)
def test_rows_follow_the_schema(engine):
    """rows() gives one dict per subset with exactly SEARCH_COLUMNS, including every column the issue lists."""
    res = _result("kim2020", "elevation", engine=engine)
    rows = res.rows()
    assert len(rows) == 63
    assert all(list(r) == SEARCH_COLUMNS for r in rows)
    assert set(ISSUE_COLUMNS) <= set(SEARCH_COLUMNS)
    assert {r["muscles"] for r in rows if r["size"] == 3} >= {"MR+SR+IR", "LR+SR+IO"}


@pytest.mark.parametrize("engine", ENGINES)
def test_max_size_limits_the_subsets(engine):
    """max_size=2 tests the 21 subsets of one or two muscles only."""
    res = search_subsets(_model("kim2020"), motion="adduction", max_size=2, engine=engine)
    assert len(res.subsets) == 21 and res.min_size() is None


@pytest.mark.parametrize("engine", ENGINES)
def test_search_reuses_its_built_problems(monkeypatch, engine):
    """After a first search, searching 63 subsets again builds no cvxpy problem and no ForceSolver (no rebuild)."""
    import cvxpy as cp

    model = _model("kim2020")
    searcher = SubsetSearcher(engine=engine)
    search_subsets(model, motion="elevation", searcher=searcher)
    built = []
    real_problem, real_solver = cp.Problem.__init__, ForceSolver.__init__

    def counting_problem(self, *args, **kwargs):
        built.append("cvxpy.Problem")
        real_problem(self, *args, **kwargs)

    def counting_solver(self, *args, **kwargs):
        built.append("ForceSolver")
        real_solver(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "__init__", counting_problem)
    monkeypatch.setattr(ForceSolver, "__init__", counting_solver)
    for motion in ("intorsion", "adduction"):
        res = search_subsets(model, motion=motion, orientation=(10, -5, 0), searcher=searcher)
        assert len(res.subsets) == 63 and res.minimal_sets()
    assert built == []


def test_solver_failure_becomes_rows_not_a_crash(monkeypatch):
    """When the balance LPs fail (lp engine), every subset comes back as a row with status 'error', unbalanced."""
    searcher = SubsetSearcher(engine="lp")

    def boom(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(search_mod.BlockBalanceLP, "solve", boom)
    monkeypatch.setattr(search_mod.BalanceLP, "solve", boom)
    res = search_subsets(_model("kim2020"), motion="elevation", searcher=searcher)
    assert len(res.subsets) == 63
    assert all(s.status == "error" and "exploded" in s.message and not s.balanced for s in res.subsets)
    assert len(res.rows()) == 63


# --- bad input ----------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,match", [
    (dict(motion="sideways"), "unknown motion"),
    (dict(motion="elevation", subsets=["SR+XX"]), "unknown muscle"),
    (dict(motion="elevation", subsets=[""]), "empty muscle set"),
    (dict(motion="elevation", subsets=[()]), "empty muscle set"),
    (dict(torque=[0.0, 0.0, 0.0]), "zero"),
    (dict(torque=[np.nan, 0.0, 1e-5]), "finite"),
    (dict(motion="elevation", orientation=(0.0, math.inf, 0.0)), "finite"),
    (dict(motion="elevation", max_size=0), "max_size"),
    (dict(motion="elevation", rtol=-1.0), "rtol"),
])
@pytest.mark.parametrize("engine", ENGINES)
def test_bad_input_raises_input_error(kwargs, match, engine):
    """Unknown motion or muscle, empty subset, zero or non-finite torque, non-finite orientation raise InputError."""
    with pytest.raises(InputError, match=match):
        search_subsets(_model("kim2020"), engine=engine, **kwargs)


def test_unknown_engine_is_refused():
    """An engine other than exact or lp raises InputError naming the choices, as does one that contradicts the searcher."""
    with pytest.raises(InputError, match="exact, lp"):
        search_subsets(_model("kim2020"), motion="elevation", engine="simplex")
    with pytest.raises(InputError, match="searcher"):
        search_subsets(_model("kim2020"), motion="elevation", engine="lp", searcher=SubsetSearcher())


@pytest.mark.parametrize("argv", [
    ["search", "--motion", "sideways"],
    ["search", "--torque", "0,0,0"],
    ["search", "--orientation", "nan,0,0"],
    ["search", "--max-size", "7"],
    ["search", "--problem", "no-such-anatomy"],
    ["search", "--torque", "0,0,0", "--method", "lp"],
])
def test_cli_bad_input_exits_2_with_one_line(argv, capsys):
    """Bad input to 'eomopt search' exits with code 2 and a one-line message, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("eomopt search: error:")


def test_cli_unknown_engine_exits_2(capsys):
    """'eomopt search --method simplex' exits 2 naming the choices (argparse, and so does the former name --engine)."""
    for option in ("--method", "--engine"):
        with pytest.raises(SystemExit) as exc:
            main(["search", option, "simplex"])
        assert exc.value.code == 2
        assert "invalid choice: 'simplex'" in capsys.readouterr().err


@pytest.mark.parametrize("engine", ENGINES)
def test_cli_writes_csv_and_prints_ranked_sets(tmp_path, capsys, engine):
    """'eomopt search --motion depression --output F' prints the minimal sets and writes 63 schema rows."""
    out = tmp_path / "s.csv"
    assert main(["search", "--motion", "depression", "--method", engine, "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert "depression:" in text and "MR+IR+SO" in text
    frame = pd.read_csv(out)
    assert list(frame.columns) == SEARCH_COLUMNS and len(frame) == 63
    assert frame["minimal"].sum() == len(_result("kim2020", "depression", engine=engine).minimal_sets())
    assert set(frame["lp_solver"]) == ({"exact"} if engine == "exact" else {"highs"})
