"""Tests of eomopt.exact.scaling: exact power-of-two normalisation, safe at any scale."""

from __future__ import annotations

import numpy as np
import pytest
from exact_cases import TORQUE_NM, geometry, packed

from eomopt.exact.layout import D_A, D_B, D_L, D_P, D_Q, D_U


def test_power_of_two_column_scaling_leaves_the_problem_bit_identical():
    """Multiplying a column (a strength) by 2^k and the torque by 2^j changes nothing after normalisation."""
    G = geometry("kim2020", (10, 5, 0))[0]
    T = np.array([1e-6, -2e-6, TORQUE_NM])
    D1 = packed(G, T)[0]
    G2 = G.copy()
    G2[:, 3] *= 2.0**40
    G2[:, 0] *= 2.0**-30
    D2 = packed(G2, T * 2.0**100)[0]
    np.testing.assert_array_equal(D1[D_A:D_A + 3], D2[D_A:D_A + 3])
    np.testing.assert_array_equal(D1[D_B], D2[D_B])


@pytest.mark.parametrize("scale", [1e160, 1e-200, 1e300, 1e-300])
def test_normalised_numbers_are_order_one_at_any_scale(scale):
    """Columns have max-abs in [1/2, 1), the torque max-abs in [1/2, 1), whatever the SI scale."""
    G = geometry("kim2020", (0, 0, 0))[0] * scale
    T = np.array([0.3, -0.2, 1.0]) * scale
    D = packed(G, T)[0]
    colmax = np.abs(D[D_A:D_A + 3]).max(axis=0)
    assert np.all((colmax >= 0.5) & (colmax < 1))
    assert 0.5 <= np.abs(D[D_B, :3]).max() < 1


def test_bounds_scale_with_the_forces():
    """l̂ = l 2^-k, û = u 2^-k: the box is mapped exactly; +inf stays +inf."""
    G = geometry("kim2020", (0, 0, 0))[0]
    lower = np.full(6, 1e-3)
    upper = np.array([1.0, 2.0, np.inf, 3.0, 4.0, 5.0])
    D, W, IW, am, k, etau, E = packed(G, np.array([0, 0, TORQUE_NM]), lower, upper)
    np.testing.assert_array_equal(D[D_L], np.ldexp(lower, -k))
    assert D[D_U, 2] == np.inf
    np.testing.assert_array_equal(D[D_U, [0, 1, 3, 4, 5]], np.ldexp(upper[[0, 1, 3, 4, 5]], -k[[0, 1, 3, 4, 5]]))


def test_l2_objective_is_rescaled_by_a_constant():
    """Σ ½ p̂ x̂² × 2^E = Σ F² for any F (the minimiser does not move)."""
    G = geometry("kim2020", (0, 0, 0))[0]
    G[:, 2] *= 1e6
    D, W, IW, am, k, etau, E = packed(G, np.array([0, 0, TORQUE_NM]))
    F = np.linspace(1e-4, 6e-4, 6)
    x = np.ldexp(F, -k)
    np.testing.assert_allclose(np.ldexp(np.sum(0.5 * D[D_P] * x**2), E), np.sum(F**2), rtol=1e-15)
    assert D[D_P].max() == 2.0 and np.all(D[D_Q] == 0)


def test_l1_and_elastic_coefficients():
    """Σ q̂ x̂ × 2^E = Σ w F (l1) and the elastic ρ term scales with the same constant as ‖F‖²."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([0, 0, TORQUE_NM])
    F = np.linspace(1e-4, 6e-4, 6)
    w = np.array([1, 2, 3, 4, 5, 6.0])
    D, W, IW, am, k, etau, E = packed(G, T, formulation="l1", weights=w)
    np.testing.assert_allclose(np.ldexp(np.sum(D[D_Q] * np.ldexp(F, -k)), E), w @ F, rtol=1e-15)
    D, W, IW, am, k, etau, E = packed(G, T, formulation="elastic", rho=3e-4)
    x = np.ldexp(F, -k)
    np.testing.assert_allclose(np.ldexp(np.sum(0.5 * D[D_P] * x**2 + D[D_Q] * x), E), F @ F + 3e-4 * F.sum(),
                               rtol=1e-15)


def test_the_engine_has_no_rho_of_its_own():
    """ρ belongs to the elastic formulation: the engine takes it from the formulation or refuses without it."""
    from eomopt.errors import InputError
    from eomopt.exact import solve_batch
    from eomopt.formulations.convex import Elastic

    assert Elastic().kernel_params() == {"rho": Elastic().rho}
    with pytest.raises(InputError, match="needs rho"):
        solve_batch(np.zeros((1, 3, 6)), np.zeros((1, 3)), formulation="elastic")
