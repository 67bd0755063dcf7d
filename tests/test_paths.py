"""Muscle paths, the tangent-point model and the moment matrix G."""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import moment_matrix, muscle_geometry
from eomopt.model.muscles import MUSCLES

# Table 1 main actions: (muscle, axis index, sign). Axes: x elevation, y extorsion, z adduction.
MAIN_ACTIONS = [
    ("MR", 2, +1), ("LR", 2, -1),
    ("SR", 0, +1), ("SR", 1, -1), ("SR", 2, +1),
    ("IR", 0, -1), ("IR", 1, +1), ("IR", 2, +1),
    ("SO", 1, -1), ("SO", 0, -1), ("SO", 2, -1),
    ("IO", 1, +1), ("IO", 0, +1), ("IO", 2, -1),
]


@pytest.mark.parametrize("muscle,axis,sign", MAIN_ACTIONS)
def test_primary_columns_carry_table1_signs(kim, muscle, axis, sign):
    """At primary position each column of G has the sign of the paper's Table 1 actions."""
    G = moment_matrix(kim)
    assert np.sign(G[axis, MUSCLES.index(muscle)]) == sign


def test_every_muscle_wraps_at_primary_position(anatomy):
    """At primary position every muscle of every bundled anatomy wraps on the globe."""
    assert muscle_geometry(anatomy).wrapping.all()


def test_wrapping_moment_has_the_wrapping_radius(kim):
    """While wrapping, the moment per unit tension has norm r_i and is normal to the muscle plane."""
    geo = muscle_geometry(kim)
    assert np.allclose(np.linalg.norm(geo.arms, axis=0), kim.wrap_radii)
    for i, m in enumerate(kim.muscles):
        assert abs(geo.arms[:, i] @ m.pulley) < 1e-15
        assert abs(geo.arms[:, i] @ geo.insertions[i]) < 1e-15


def test_tangent_point_is_tangent(kim):
    """The segment from the tangent point to the pulley is perpendicular to the radius."""
    geo = muscle_geometry(kim)
    for i, m in enumerate(kim.muscles):
        t = geo.tangent_points[i]
        assert np.linalg.norm(t) == pytest.approx(kim.wrap_radii[i])
        assert abs(t @ (m.pulley - t)) < 1e-12


def test_column_scale_is_lambda_in_moment_mode(kim):
    """In the default strength mode the columns of G are λ times the moment arms."""
    geo = muscle_geometry(kim)
    assert np.allclose(geo.G, geo.arms * kim.strengths)


def test_capacity_mode_keeps_physical_arms(kim):
    """In capacity mode G holds the physical moment arms."""
    geo = muscle_geometry(kim.replace(strength_mode="capacity"))
    assert np.allclose(geo.G, geo.arms)


def test_eyeball_mode_scales_moment_not_direction(kim):
    """The eyeball wrapping radius rescales each moment but keeps its direction."""
    a = muscle_geometry(kim).arms
    b = muscle_geometry(kim.replace(wrap_mode="eyeball")).arms
    cos = np.sum(a * b, axis=0) / np.linalg.norm(a, axis=0) / np.linalg.norm(b, axis=0)
    assert np.allclose(cos, 1.0)
    assert np.allclose(np.linalg.norm(b, axis=0), kim.radius)


def test_insertion_turns_with_the_globe(kim):
    """The insertion is rotated with the globe; pulley and origin are not."""
    o = Orientation.from_fick(15, -5, 3)
    geo = muscle_geometry(kim, o)
    assert np.allclose(geo.insertions, o.rotation.apply(kim.points("insertion")))


def _unwrap_yaw(model, i, lo, hi):
    """Yaw (deg) at which muscle i stops wrapping, between lo and hi."""
    def gap(yaw):
        geo = muscle_geometry(model, Orientation.from_fick(yaw, 0, 0))
        m = model.muscles[i]
        p, P, r = geo.insertions[i], m.pulley, model.wrap_radii[i]
        return np.arccos(p @ P / (r * np.linalg.norm(P))) - np.arccos(r / np.linalg.norm(P))
    return brentq(gap, lo, hi, xtol=1e-13)


def test_lateral_rectus_unwraps_in_strong_abduction(kim):
    """LR wraps at primary position and no longer wraps in strong abduction (the transition exists)."""
    assert muscle_geometry(kim, Orientation.from_fick(-60, 0, 0)).wrapping[0] == np.False_
    assert muscle_geometry(kim).wrapping[0]


def test_moment_matrix_is_continuous_through_unwrapping(kim):
    """G and the path length are continuous where LR stops wrapping."""
    yaw = _unwrap_yaw(kim, 0, -80, 0)
    eps = 1e-7
    before = muscle_geometry(kim, Orientation.from_fick(yaw + eps, 0, 0))
    after = muscle_geometry(kim, Orientation.from_fick(yaw - eps, 0, 0))
    assert before.wrapping[0] and not after.wrapping[0]
    assert np.allclose(before.arms[:, 0], after.arms[:, 0], atol=1e-9 * kim.radius)
    assert before.lengths[0] == pytest.approx(after.lengths[0], abs=1e-10)


def _fd_arms(model, orientation, h=1e-6):
    """−∂l/∂θ about each world axis by central differences (m)."""
    out = np.empty((3, 6))
    for k in range(3):
        axis = np.eye(3)[k]
        plus = Orientation(Rotation.from_rotvec(h * axis) * orientation.rotation)
        minus = Orientation(Rotation.from_rotvec(-h * axis) * orientation.rotation)
        out[k] = -(muscle_geometry(model, plus).lengths - muscle_geometry(model, minus).lengths) / (2 * h)
    return out


@pytest.mark.parametrize("fick", [(0, 0, 0), (20, 10, -5), (-25, -15, 4), (-70, 0, 0), (10, 35, 0)])
def test_moment_arm_is_minus_length_derivative(anatomy, fick):
    """The unscaled moment arm about each axis equals −∂l/∂θ, wrapping or not."""
    o = Orientation.from_fick(*fick)
    assert np.allclose(muscle_geometry(anatomy, o).arms, _fd_arms(anatomy, o), atol=1e-9)


def test_length_derivative_holds_in_eyeball_mode(kim):
    """−∂l/∂θ matches the moment arms also with the paper's single globe radius."""
    model = kim.replace(wrap_mode="eyeball")
    o = Orientation.from_fick(-30, 12, 0)
    assert np.allclose(muscle_geometry(model, o).arms, _fd_arms(model, o), atol=1e-9)


def test_path_length_at_primary_is_plausible(kim):
    """Path lengths at primary position are 3–8 cm (origin → pulley → globe)."""
    lengths = muscle_geometry(kim).lengths
    assert np.all((lengths > 0.03) & (lengths < 0.08))


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_angle = st.floats(-35, 35)


@settings(max_examples=40, deadline=None)
@given(_angle, _angle, st.floats(-10, 10))
def test_moment_arm_is_minus_length_derivative_anywhere(kim, yaw, pitch, roll):
    """Property: at any orientation in the ±35° field the moment arms equal −∂l/∂θ."""
    o = Orientation.from_fick(yaw, pitch, roll)
    assert np.allclose(muscle_geometry(kim, o).arms, _fd_arms(kim, o), atol=2e-9)


# --- the tangent-point model is the special case of the general sphere path ------------------
import json  # noqa: E402
from pathlib import Path  # noqa: E402

from eomopt.errors import ProblemError  # noqa: E402
from eomopt.mechanics.paths import batch_geometry, moment_arms, wrap_paths  # noqa: E402
from eomopt.model import load_problem  # noqa: E402

_REFERENCE = json.loads((Path(__file__).parent / "data" / "tangent_point_reference.json").read_text())


@pytest.mark.parametrize("case", sorted(_REFERENCE["cases"]))
def test_tangent_point_results_unchanged(case):
    """Lengths, moments, wrap states and tangent points equal the tangent-point code's (commit dba972a) to 1e-12."""
    name, mode = case.split("/")
    model = load_problem(name)
    model = model if model.wrap_mode == mode else model.replace(wrap_mode=mode)
    for fick, rec in zip(_REFERENCE["orientations_fick_deg"], _REFERENCE["cases"][case]):
        geo = muscle_geometry(model, Orientation.from_fick(*fick))
        np.testing.assert_allclose(geo.lengths, rec["lengths"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(geo.arms, rec["arms"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(geo.tangent_points, rec["tangent_points"], rtol=0, atol=1e-12)
        assert geo.wrapping.tolist() == rec["wrapping"]


def test_reference_covers_straight_paths():
    """The recorded tangent-point numbers include muscles that do not wrap (the straight branch is tested too)."""
    assert any(not w for recs in _REFERENCE["cases"].values() for r in recs for w in r["wrapping"])


def test_arc_starts_at_the_insertion_when_it_lies_on_the_sphere(kim):
    """With the insertion on its sphere the arc starts at the insertion."""
    geo = muscle_geometry(kim, Orientation.from_fick(12, -7, 3))
    np.testing.assert_allclose(geo.arc_starts, geo.insertions, rtol=0, atol=1e-15)


# --- general sphere wrapping (OpenSim's WrapSphere) ----------------------------------------
@pytest.fixture(scope="module")
def upat():
    """The UPAT OpenSim model (insertions up to 1 mm outside the 12 mm sphere)."""
    return load_problem("upat-v1")


def _shortest_leg(P, p, r):
    """Shortest path P → p around a circle of radius r at the origin, by numerical minimisation (m)."""
    from scipy.optimize import minimize

    e1 = P / np.linalg.norm(P)
    e2 = p - (p @ e1) * e1
    e2 /= np.linalg.norm(e2)
    to2d = lambda v: np.array([v @ e1, v @ e2])  # noqa: E731
    A, B = to2d(P), to2d(p)

    def clearance(a, b):  # distance of the segment a–b from the centre
        t = np.clip(-(a @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
        return np.linalg.norm(a + t * (b - a))

    def length(t):
        T1, T2 = r * np.array([np.cos(t[0]), np.sin(t[0])]), r * np.array([np.cos(t[1]), np.sin(t[1])])
        inside = max(0.0, r * (1 - 1e-12) - clearance(A, T1)) + max(0.0, r * (1 - 1e-12) - clearance(T2, B))
        return np.linalg.norm(A - T1) + r * abs(t[1] - t[0]) + np.linalg.norm(T2 - B) + 10.0 * inside

    gamma = np.arctan2(B[1], B[0])
    best = minimize(length, [0.3 * gamma, 0.7 * gamma], method="Nelder-Mead",
                    options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 20000})
    return best.fun


@pytest.mark.parametrize("seed", range(5))
def test_wrapped_leg_is_the_shortest_path_around_the_sphere(seed):
    """Where the segment enters the sphere, the leg length is the minimum over tangent-arc-tangent paths."""
    rng = np.random.default_rng(seed)
    r = 0.012
    while True:
        P = rng.normal(size=3)
        P *= rng.uniform(0.015, 0.03) / np.linalg.norm(P)
        p = rng.normal(size=3)
        p *= rng.uniform(r, 0.0135) / np.linalg.norm(p)
        res = wrap_paths(P, p, r)
        if res.wrapping:
            break
    assert float(res.lengths) == pytest.approx(_shortest_leg(P, p, r), abs=1e-10)


def test_straight_leg_where_the_segment_misses_the_sphere():
    """An insertion off the sphere that sees the pulley gives the straight segment, tangent point = insertion."""
    P, p = np.array([0.0, -0.02, 0.0]), np.array([0.0125, -0.008, 0.0])
    res = wrap_paths(P, p, 0.012)
    assert not res.wrapping
    assert float(res.lengths) == pytest.approx(np.linalg.norm(P - p), abs=1e-18)
    np.testing.assert_array_equal(res.tangent_points, p)


def test_insertion_on_the_sphere_gives_the_tangent_point_length():
    """With |p| = r the leg is r (γ − β) + √(d² − r²) (the paper's model)."""
    r, P = 0.012, np.array([0.0, -0.03, 0.004])
    p = r * np.array([1.0, 0.2, 0.1]) / np.linalg.norm([1.0, 0.2, 0.1])
    d = np.linalg.norm(P)
    gamma, beta = np.arccos(p @ P / (r * d)), np.arccos(r / d)
    assert float(wrap_paths(P, p, r).lengths) == pytest.approx(r * (gamma - beta) + np.sqrt(d * d - r * r), abs=1e-15)


def test_kernel_broadcasts_over_batch_dimensions(upat):
    """wrap_paths over (anatomies, orientations, muscles) equals the loop over its elements."""
    rng = np.random.default_rng(1)
    pulleys = upat.points("pulley")[None, None] + rng.normal(scale=5e-4, size=(4, 1, 6, 3))  # 4 anatomies
    rots = Rotation.from_euler("ZXY", rng.uniform(-0.5, 0.5, size=(5, 3)))  # 5 orientations
    ins = np.einsum("nij,mj->nmi", rots.as_matrix(), upat.points("insertion"))[None]  # (1, 5, 6, 3)
    res = wrap_paths(pulleys, ins, 0.012)
    assert res.lengths.shape == (4, 5, 6) and res.arms.shape == (4, 5, 6, 3)
    for a in range(4):
        for n in range(5):
            for i in range(6):
                one = wrap_paths(pulleys[a, 0, i], ins[0, n, i], 0.012)
                assert float(one.lengths) == res.lengths[a, n, i]
                np.testing.assert_array_equal(one.arms, res.arms[a, n, i])


def _fd_fick(model, fick_deg, h=1e-6):
    """−∂l/∂(yaw, pitch, roll) by central differences (m per rad)."""
    out = np.empty((3, 6))
    for k in range(3):
        step = np.zeros(3)
        step[k] = np.degrees(h)
        plus = muscle_geometry(model, np.asarray(fick_deg) + step).lengths
        minus = muscle_geometry(model, np.asarray(fick_deg) - step).lengths
        out[k] = -(plus - minus) / (2 * h)
    return out


@pytest.mark.parametrize("fick", [(0, 0, 0), (30, 0, 0), (-30, 20, 8), (25, -30, -10), (-10, 30, 5)])
def test_off_sphere_moment_arms_are_minus_length_derivative(upat, fick):
    """With the insertions off the sphere, the world-axis arms equal −∂l/∂θ (wrapping or straight)."""
    o = Orientation.from_fick(*fick)
    assert np.allclose(muscle_geometry(upat, o).arms, _fd_arms(upat, o), atol=1e-9)


@pytest.mark.parametrize("fick", [(0, 0, 0), (20, 10, -5), (-25, -15, 4), (30, 30, 10)])
def test_fick_moment_arms_are_minus_length_derivative(upat, kim, fick):
    """moment_arms gives −∂l/∂(yaw, pitch, roll), the derivatives along the Fick coordinates."""
    for model in (upat, kim):
        np.testing.assert_allclose(moment_arms(model, fick), _fd_fick(model, fick), rtol=0, atol=1e-9)


def test_fick_moment_arms_at_primary_are_the_world_arms_reordered(upat):
    """At primary position yaw, pitch, roll are the z, x, y axes."""
    geo = muscle_geometry(upat)
    np.testing.assert_allclose(moment_arms(upat), geo.arms[[2, 0, 1]], rtol=0, atol=1e-18)


def _transition_yaw(model, i, lo, hi, pitch=0.0):
    """Yaw (deg) where muscle i starts or stops wrapping, by bisection on the arc angle."""
    def arc(yaw):  # γ − β₁ − β₂, computed here from the points
        P = model.muscles[i].pulley
        p = Orientation.from_fick(yaw, pitch, 0).rotation.apply(model.wrap_insertions[i])
        d1, d2, r = np.linalg.norm(P), np.linalg.norm(p), model.wrap_radii[i]
        gamma = np.arctan2(np.linalg.norm(np.cross(P, p)), P @ p)
        return gamma - np.arccos(r / d1) - np.arccos(r / d2)
    return brentq(arc, lo, hi, xtol=1e-13)


def test_off_sphere_geometry_is_continuous_through_the_transition(upat):
    """MR (insertion 1 mm off the sphere) wraps in abduction and not in adduction; l and arms are continuous there."""
    i = MUSCLES.index("MR")
    assert muscle_geometry(upat, (-30, 0, 0)).wrapping[i] and not muscle_geometry(upat, (30, 0, 0)).wrapping[i]
    yaw = _transition_yaw(upat, i, -30, 30)
    eps = 1e-7  # deg
    before, after = muscle_geometry(upat, (yaw - eps, 0, 0)), muscle_geometry(upat, (yaw + eps, 0, 0))
    assert before.wrapping[i] != after.wrapping[i]
    slope = -(after.lengths[i] - before.lengths[i]) / np.radians(2 * eps)  # −∂l/∂yaw across the transition
    assert slope == pytest.approx(before.arms[2, i], rel=1e-5)
    np.testing.assert_allclose(before.arms[:, i], after.arms[:, i], rtol=0, atol=1e-10)
    np.testing.assert_allclose(before.directions[i], after.directions[i], rtol=0, atol=1e-8)


def test_directions_are_unit_and_tangent(upat):
    """Directions are unit vectors from the tangent point to the pulley, perpendicular to the radius when wrapping."""
    geo = muscle_geometry(upat, (15, -10, 5))
    np.testing.assert_allclose(np.linalg.norm(geo.directions, axis=1), 1.0, rtol=0, atol=1e-15)
    for i, m in enumerate(upat.muscles):
        towards = m.pulley - geo.tangent_points[i]
        np.testing.assert_allclose(geo.directions[i], towards / np.linalg.norm(towards), rtol=0, atol=1e-15)
        if geo.wrapping[i]:
            assert abs(geo.tangent_points[i] @ geo.directions[i]) < 1e-15
            assert np.linalg.norm(geo.arc_starts[i]) == pytest.approx(geo.radii[i], abs=1e-15)


def test_arms_are_tangent_point_cross_direction(upat):
    """The moment per unit tension is (tangent point) × (direction)."""
    geo = muscle_geometry(upat, (-20, 25, -5))
    np.testing.assert_allclose(geo.arms, np.cross(geo.tangent_points, geo.directions).T, rtol=0, atol=1e-18)


def test_batch_geometry_equals_one_orientation_at_a_time(upat):
    """batch_geometry stacks muscle_geometry over N orientations."""
    fick = np.array([[0, 0, 0], [10, -20, 5], [-30, 30, -10]], dtype=float)
    batch = batch_geometry(upat, fick)
    assert batch.G.shape == (3, 3, 6) and batch.lengths.shape == (3, 6) and batch.directions.shape == (3, 6, 3)
    for n, f in enumerate(fick):
        one = muscle_geometry(upat, f)
        for key in ("arms", "G", "lengths", "wrapping", "insertions", "tangent_points", "arc_starts", "directions"):
            np.testing.assert_array_equal(getattr(batch, key)[n], getattr(one, key))
        np.testing.assert_allclose(batch.moment_arms[n], moment_arms(upat, f), rtol=0, atol=1e-17)


def test_wrap_centre_off_the_globe_centre_keeps_exact_moment_arms(upat):
    """A wrap sphere centred off the rotation centre (turning with the globe) still gives arms = −∂l/∂θ."""
    centre = np.array([0.0004, -0.0003, 0.0002])
    model = upat.replace(muscles=tuple(m.moved(wrap_centre=centre, wrap_radius=0.0115) for m in upat.muscles))
    o = Orientation.from_fick(15, -10, 4)
    geo = muscle_geometry(model, o)
    assert geo.wrapping.any()
    assert np.allclose(geo.arms, _fd_arms(model, o), atol=1e-9)
    wrapped = geo.wrapping
    radii = np.linalg.norm(geo.tangent_points - o.rotation.apply(centre), axis=1)
    np.testing.assert_allclose(radii[wrapped], 0.0115, rtol=0, atol=1e-15)


def test_via_points_add_their_length(upat):
    """A via point between origin and pulley lengthens the path by the detour and leaves the arms unchanged."""
    lr = upat.muscles[0]
    via = 0.5 * (lr.origin + lr.pulley) + np.array([0.002, 0.0, 0.0])
    model = upat.replace(muscles=(lr.moved(via_points=[via]),) + upat.muscles[1:])
    detour = np.linalg.norm(via - lr.origin) + np.linalg.norm(lr.pulley - via) - np.linalg.norm(lr.pulley - lr.origin)
    a, b = muscle_geometry(upat, (10, 5, 0)), muscle_geometry(model, (10, 5, 0))
    assert b.lengths[0] - a.lengths[0] == pytest.approx(detour, abs=1e-15)
    np.testing.assert_array_equal(a.arms, b.arms)


# --- issue 11: insertion, pulley and centre in a line -------------------------------------------
def _collinear_io(kim):
    """kim2020 with the IO insertion diametrically opposite its pulley (I × P = 0)."""
    io = kim.muscles[5]
    insertion = -io.pulley / np.linalg.norm(io.pulley) * np.linalg.norm(io.insertion)
    return kim.muscles[:5] + (io.moved(insertion=insertion),)


def test_insertion_pulley_and_centre_in_a_line_is_refused_at_load(kim):
    """A muscle whose insertion is opposite its pulley through the centre is refused, naming the muscle."""
    with pytest.raises(ProblemError, match="in a line at primary position") as info:
        kim.replace(muscles=_collinear_io(kim))
    assert info.value.muscle == "IO"


def test_insertion_pulley_and_centre_in_a_line_at_an_orientation_is_refused(kim):
    """An orientation that puts an insertion opposite its pulley is refused, naming the muscle and the orientation."""
    io = kim.muscles[5]
    target = -io.pulley / np.linalg.norm(io.pulley)
    rot, _ = Rotation.align_vectors([target], [io.insertion / np.linalg.norm(io.insertion)])
    fick = Orientation(rot).fick()
    with pytest.raises(ProblemError, match=r"in a line at orientation \(yaw, pitch, roll\)") as info:
        muscle_geometry(kim, Orientation(rot))
    assert info.value.muscle == "IO" and f"{fick[0]:.6g}" in str(info.value)
    with pytest.raises(ProblemError, match="in a line"):
        batch_geometry(kim, [Orientation.primary(), Orientation(rot)])


def test_nearly_collinear_geometry_is_still_continuous(kim):
    """Just outside the refused cone (sine 1e-5) G changes by at most ~1e-4 of a moment arm under a 1e-12 m move."""
    io = kim.muscles[5]
    P = io.pulley
    away = np.cross(P, [0.0, 0.0, 1.0])
    away /= np.linalg.norm(away)
    p = -P / np.linalg.norm(P) * 0.012 + 0.012e-5 * away
    a = wrap_paths(P, p, 0.012)
    b = wrap_paths(P, p + 1e-12 * np.cross(away, P / np.linalg.norm(P)), 0.012)
    assert not a.degenerate and not b.degenerate
    assert np.linalg.norm(a.arms - b.arms) < 1e-4 * 0.012


@settings(max_examples=40, deadline=None)
@given(_angle, _angle, st.floats(-10, 10))
def test_off_sphere_moment_arms_are_minus_length_derivative_anywhere(upat, yaw, pitch, roll):
    """Property: with insertions off the sphere, at any orientation of the ±35° field the arms equal −∂l/∂θ."""
    o = Orientation.from_fick(yaw, pitch, roll)
    assert np.allclose(muscle_geometry(upat, o).arms, _fd_arms(upat, o), atol=2e-9)
