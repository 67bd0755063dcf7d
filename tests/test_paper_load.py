"""``eomopt paper --load``: the paper's claims with the simulated cases under the orbit's load."""

from __future__ import annotations

import numpy as np
import pytest

from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.mechanics.orbit import OrbitalTissue
from eomopt.model import load_problem
from eomopt.paper.anatomy import Anatomy
from eomopt.paper.claims import claim
from eomopt.paper.evaluation import evaluate_paper


@pytest.fixture(scope="module")
def kim():
    return load_problem("kim2020")


def test_hold_is_refused_with_its_reason(kim):
    """load = hold has no motion to check: an InputError naming the loads the claims take."""
    with pytest.raises(InputError, match="inertial or orbital"):
        Anatomy("kim2020", kim, load="hold")


def test_cli_refuses_hold_in_one_line(capsys):
    """eomopt paper --load hold: exit 2, one line naming the choices."""
    with pytest.raises(SystemExit) as exc:  # argparse's own exit, after its one line
        main(["paper", "--load", "hold"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inertial" in err[0] and "orbital" in err[0]


def test_simulated_case_carries_the_orbits_torque(kim):
    """Under load orbital the SO+IR+MR depression's muscles also deliver k_p θ + k_c |θ|² θ + k_v ω (0 when inertial)."""
    case = "depression-SO+IR+MR"
    orbital = Anatomy("kim2020", kim, load="orbital").simulation(case).history
    inertial = Anatomy("kim2020", kim).simulation(case).history
    load_cols = ["load_x_Nm", "load_y_Nm", "load_z_Nm"]
    assert (inertial[load_cols].to_numpy() == 0).all() and set(orbital["load"]) == {"orbital"}
    last = orbital.iloc[-1]
    theta = last[["rotvec_x_rad", "rotvec_y_rad", "rotvec_z_rad"]].to_numpy(dtype=float)
    omega = last[["omega_x_rad_s", "omega_y_rad_s", "omega_z_rad_s"]].to_numpy(dtype=float)
    tissue = OrbitalTissue.of(kim)
    # the orbit's part of the target torque: what the muscles deliver on top of I θ''
    expected = tissue.stiffness * theta + tissue.cubic * (theta @ theta) * theta + tissue.viscosity * omega
    np.testing.assert_allclose(last[load_cols].to_numpy(dtype=float), expected, rtol=1e-6, atol=1e-15)
    assert np.linalg.norm(expected) > 10 * np.linalg.norm(inertial.iloc[-1][["target_x_Nm", "target_y_Nm",
                                                                             "target_z_Nm"]].to_numpy(dtype=float))


def test_static_claims_do_not_change_with_the_load():
    """Eq. 6 (static, at primary position at rest) gives the same finding under both loads; the report says which."""
    eq6 = [claim("eq6")]
    a = evaluate_paper("kim2020", variants=False, claims=eq6)
    b = evaluate_paper("kim2020", variants=False, claims=eq6, load="orbital")
    fa, fb = a.findings["eq6"][0], b.findings["eq6"][0]
    assert (fa.verdict, fa.short, fa.detail) == (fb.verdict, fb.short, fb.detail)
    assert b.anatomies[0].load == "orbital" and a.anatomies[0].load == "inertial"
