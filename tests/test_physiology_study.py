"""The fixation-tension study, Collins' band and verdicts, and reports/physiology.md."""

import numpy as np
import pandas as pd
import pytest

from eomopt.analysis import physiology as ph
from eomopt.cli.main import main
from eomopt.mechanics.orientation import Orientation
from eomopt.model.problem_file import load_problem
from eomopt.tables import SOLVE


def test_band_passes_through_collins_anchor_points():
    """The band is 8–12 g at its vertex (15° off-direction) and 35–45 g at 47.5° on-direction."""
    lo, hi = ph.band_g([-15.0, 47.5])
    assert np.allclose(lo, [8, 35]) and np.allclose(hi, [12, 45])


def test_on_direction_of_lr_and_mr():
    """LR's on-direction is abduction (negative yaw), MR's adduction; other muscles have no band."""
    assert ph.on_direction_deg("LR", 20) == -20 and ph.on_direction_deg("MR", 20) == 20
    with pytest.raises(ValueError):
        ph.on_direction_deg("SR", 0)


def _rows(lr, mr):
    yaws = np.arange(-50, 51, 5)
    return [{"problem": "p", "formulation": "f", "yaw_deg": float(y), "pitch_deg": 0.0,
             "tension_LR_N": float(a) * ph.GRAM_N, "tension_MR_N": float(b) * ph.GRAM_N}
            for y, a, b in zip(yaws, lr(yaws), mr(yaws))]


def test_verdicts_of_a_curve_inside_the_band():
    """A curve down the middle of the band is inside at every anchor point."""
    mid = lambda u: np.mean(ph.band_g(u), axis=0)  # noqa: E731
    rows = _rows(lambda y: mid(-y), lambda y: mid(y))
    assert {v.verdict for v in ph.verdicts(rows)} == {"inside"}


def test_verdicts_of_a_curve_that_misses():
    """A curve 10 g above the band misses the minimum by about 10 g minus the band's width (said in the verdict)."""
    high = lambda u: ph.band_g(u)[1] + 10  # noqa: E731
    out = ph.verdicts(_rows(lambda y: high(-y), lambda y: high(y)))
    minimum = [v for v in out if v.anchor == "minimum tension" and v.muscle == "LR"][0]
    assert minimum.verdict == "outside" and minimum.miss == "above by 10.0 g"


def test_fixation_study_rows_are_certified_solve_rows():
    """The study has 2 problems × 21 gazes × 2 formulations, every row a certified solve row of the hold load."""
    frame = SOLVE.validate(pd.DataFrame(ph.fixation_tension()))
    assert len(frame) == 84
    assert (frame["status"] == "optimal").all() and frame["certified"].all()
    assert set(frame["load"]) == {"hold"} and set(frame["motion"]) == {"hold"}
    assert sorted(set(frame["yaw_deg"])) == list(range(-50, 51, 5))


def test_lr_tension_grows_into_abduction():
    """Holding further into abduction needs more LR tension (tonic formulation, physiological model)."""
    frame = pd.DataFrame(ph.fixation_tension(problems=("upat-physiological",)))
    t = frame[frame["formulation"] == "physiological-tonic"].sort_values("yaw_deg")["tension_LR_N"].to_numpy()
    assert (np.diff(t[:10]) < 0).all()  # from −50° to −5° yaw LR's tension falls as the eye turns in


def test_cli_sweep_fixation_tension(tmp_path, capsys):
    """eomopt sweep fixation-tension writes the study's CSV with the solve columns."""
    out = tmp_path / "F.csv"
    assert main(["sweep", "fixation-tension", "--output", str(out)]) == 0
    frame = pd.read_csv(out, keep_default_na=False)
    assert list(frame.columns) == SOLVE.names and len(frame) == 84
    assert "fixation-tension: 84 rows" in capsys.readouterr().out


def test_cli_sweep_fixation_tension_refuses_engines(tmp_path):
    """The study takes no --resume (exit 2, one line)."""
    assert main(["sweep", "fixation-tension", "--output", str(tmp_path / "F.csv"), "--resume"]) == 2


def test_physiology_report(tmp_path):
    """physiology.md has the verdict table with the CSV's own numbers, its figures and files."""
    from eomopt.report.physiology import write_physiology_report

    summary, files, findings = write_physiology_report(tmp_path)
    text = (tmp_path / "physiology.md").read_text(encoding="utf-8")
    frame = pd.read_csv(tmp_path / "fixation-tension.csv")
    row = frame[(frame["problem"] == "upat-physiological") & (frame["formulation"] == "physiological-tonic")
                & (frame["yaw_deg"] == -30)]
    lr30 = float(row["tension_LR_N"].iloc[0]) / ph.GRAM_N
    assert f"| upat-physiological | physiological-tonic | LR | tension at u = +30° | {lr30:.1f} g |" in text
    for name in ("physiology-horizontal.png", "physiology-others.png", "physiology-field.png",
                 "physiology-saccades.png"):
        assert (tmp_path / name).stat().st_size > 10_000 and f"]({name})" in text
    assert "fitted" in text and "physiology.md" in summary and findings
    assert "## Saccades" in text and "## The paper's questions under the physiological load" in text


# --- saccades and the paper's questions under the physiological load -----------------------------
def test_saccade_ends_are_fixations():
    """At onset and at the end of a saccade the eye is at rest: its tensions equal those holding the same gaze."""
    tr = ph.saccade_trace(10.0, points=3)
    assert tr.certified and set(tr.statuses) == {"optimal"}
    for k in (0, -1):
        np.testing.assert_allclose(tr.tension_N[k], tr.hold_N[k], rtol=1e-5, atol=1e-7)
    assert tr.angle_deg[-1] == pytest.approx(10.0) and tr.increment_g(tr.agonist)[1] > 0


def test_orbit_stiffness_is_the_hessian_of_its_energy():
    """k_p I + k_c (|θ|² I + 2 θ θᵀ) equals central differences of the gradient of E(θ) = ½ k_p |θ|² + ¼ k_c |θ|⁴."""
    from eomopt.mechanics.orbit import OrbitalTissue

    model = load_problem("upat-physiological")
    o = Orientation.listing(-20, 15)
    tissue, th, h = OrbitalTissue.of(model), o.rotvec, 1e-6
    H = np.column_stack([(tissue.elastic(th + h * e) - tissue.elastic(th - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(ph.orbit_stiffness_matrix(model, o), H, rtol=1e-7)


def test_muscles_own_stiffness_from_length_derivatives():
    """The muscles' own stiffness equals −sym(G diag(∂t/∂l) ∂l/∂δ), both derivatives taken separately."""
    from scipy.spatial.transform import Rotation

    from eomopt.formulations import get_formulation
    from eomopt.formulations.problem import force_problem
    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.paths import muscle_geometry
    from eomopt.solvers.engine import ForceSolver

    model = load_problem("upat-physiological")
    o = Orientation.listing(-20, 0)
    fp = force_problem(model, load="hold", orientation=o, hill=True)
    form = get_formulation("physiological-tonic")
    sol = ForceSolver(form, "clarabel").solve(fp)
    a = form.activations(fp, sol.forces)
    geom = muscle_geometry(model, o)
    h = 1e-7
    t = lambda L: (lambda b: b.lower + a * (b.upper - b.lower))(hill_bounds(model, lengths=L))  # noqa: E731
    dt_dl = np.array([(t(geom.lengths + h * e) - t(geom.lengths - h * e))[i] / (2 * h)
                      for i, e in enumerate(np.eye(6))])
    dl = np.column_stack([(muscle_geometry(model, Orientation(Rotation.from_rotvec(1e-5 * e) * o.rotation)).lengths
                           - muscle_geometry(model, Orientation(Rotation.from_rotvec(-1e-5 * e) * o.rotation)).lengths)
                          / 2e-5 for e in np.eye(3)])
    J = -(geom.G * dt_dl[None, :]) @ dl
    expected = np.linalg.eigvalsh(0.5 * (J + J.T))[[0, -1]]
    own = ph.rotational_stiffness(model, o, sol.forces, a)["own"]
    np.testing.assert_allclose(own, expected, rtol=2e-3, atol=1e-7)
    assert own[0] > 0


def test_table4_at_primary_is_the_same_under_both_loads():
    """At primary gaze the orbit adds no torque: Table 4's sets and the fewest muscles agree under both loads."""
    out = ph.table4_under_loads("upat-physiological", gazes=[(0.0, 0.0), (-20.0, 0.0)])
    for motion, loads in out.items():
        if motion == "gazes":
            continue
        assert loads["inertial"]["table4_balanced"][0] == loads["orbital"]["table4_balanced"][0]
        assert loads["inertial"]["fewest"][0] == loads["orbital"]["fewest"][0] == 3


# --- against OpenSim's StaticOptimization (stored reference; live where OpenSim is installed) -------------
def test_physiological_agrees_with_opensim_static_optimization():
    """min Σ a² on upat-v4 holding gaze against OpenSim's stored StaticOptimization: the agonist of an eccentric gaze
    within 7 % and every tension within 12 mN up to 20° (the muscle curves differ: Thelen here, Millard there)."""
    from eomopt.analysis.physiology_opensim import agreement, read_reference

    ref, provenance = read_reference()
    assert provenance.startswith("OpenSim 4.") and "StaticOptimization" in provenance
    a = agreement(ref)
    assert a["certified"].all() and set(a["status"]) == {"optimal"}
    near = a[(a["yaw_deg"].abs() <= 20) & (a["pitch_deg"].abs() <= 20)]
    eccentric = near[(near["yaw_deg"] != 0) | (near["pitch_deg"] != 0)]  # at primary no muscle is an agonist
    agonists = eccentric.loc[eccentric.groupby(["yaw_deg", "pitch_deg"])["tension_N_opensim"].idxmax()]
    assert (agonists["tension_rel_diff"].abs() <= 0.07).all()
    assert (near["tension_diff_N"].abs() <= 0.012).all()


def test_opensim_static_optimization_reproduces_the_stored_reference():
    """Where OpenSim is installed, its StaticOptimization run now gives the stored numbers."""
    pytest.importorskip("opensim")
    from eomopt.analysis.physiology_opensim import opensim_static_optimization, read_reference

    live = pd.DataFrame(opensim_static_optimization(gazes=[(-20.0, 0.0)]))
    ref = read_reference()[0]
    ref = ref[(ref["yaw_deg"] == -20) & (ref["pitch_deg"] == 0)]
    np.testing.assert_allclose(live["tension_N"].to_numpy(), ref["tension_N"].to_numpy(), rtol=1e-6, atol=1e-9)
