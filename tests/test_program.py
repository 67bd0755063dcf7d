"""The canonical program (eomopt.formulations.program)."""

import numpy as np
import pytest

from eomopt.errors import FormulationError
from eomopt.formulations.program import Program


def _qp(**kw):
    base = dict(q=np.zeros(2), A=[[1.0, 1.0]], b=[1.0], lower=[0.0, 0.0], R=np.eye(2), r=[0.0, 0.0])
    base.update(kw)
    return Program(**base)


def test_objective_and_gradient_follow_the_formula():
    """f = ½‖R x − r‖² + qᵀx + c and ∇f = Rᵀ(R x − r) + q, against numbers computed here."""
    R, r, q = np.array([[2.0, 0.0], [1.0, 1.0]]), np.array([1.0, -1.0]), np.array([0.5, -2.0])
    prog = Program(q=q, R=R, r=r, constant=3.0, lower=[-np.inf, -np.inf])
    x = np.array([0.3, -0.7])
    res = R @ x - r
    assert prog.objective(x) == pytest.approx(0.5 * res @ res + q @ x + 3.0)
    assert np.allclose(prog.gradient(x), R.T @ res + q)
    assert np.allclose(prog.P, R.T @ R) and np.allclose(prog.q_total, q - R.T @ r)


def test_separable_means_a_diagonal_quadratic_term():
    """A diagonal R is separable, a full one is not."""
    assert _qp().separable
    assert not _qp(R=[[1.0, 1.0], [0.0, 1.0]]).separable


def test_shape_reports_sizes_and_bounds():
    """shape() gives the kind, sizes and which bounds are finite."""
    shape = _qp(upper=[1.0, np.inf]).shape()
    assert (shape.kind, shape.n, shape.n_eq, shape.n_ineq, shape.lower_bounded, shape.upper_bounded) == \
        ("qp", 2, 1, 0, True, True)


@pytest.mark.parametrize("kw,needle", [
    (dict(b=[1.0, 2.0]), "b must have shape"),
    (dict(A=[[1.0, 1.0, 1.0]]), "A must have 2 columns"),
    (dict(q=[np.nan, 0.0]), "q must be finite"),
    (dict(A=[[np.inf, 0.0]]), "A must be finite"),
    (dict(lower=[1.0, 0.0], upper=[0.0, 1.0]), "lower <= upper"),
    (dict(lower=[np.inf, 0.0]), "lower < inf"),
    (dict(kind="socp"), "kind must be one of"),
    (dict(kind="lp"), "no quadratic term"),
    (dict(kind="miqp"), "needs integer variables"),
    (dict(integrality=[True, False]), "has no integer variables"),
    (dict(constant=np.inf), "constant must be finite"),
    (dict(kind="closed-form"), "closed-form program is min"),
    (dict(kind="closed-form", lower=None, R=[[1.0, 0.0], [0.0, 2.0]]), "closed-form program is min"),
    (dict(labels=("a",)), "need 2 labels"),
])
def test_malformed_programs_are_refused(kw, needle):
    """Every malformed field raises FormulationError saying what is expected."""
    with pytest.raises(FormulationError, match=needle):
        _qp(**kw)


def test_closed_form_program_accepts_a_multiple_of_the_identity():
    """A closed-form program is min ½‖c x − r‖² s.t. A x = b with free variables."""
    prog = Program(q=np.zeros(2), A=[[1.0, 2.0]], b=[1.0], R=np.sqrt(2.0) * np.eye(2), r=[0.0, 0.0],
                   kind="closed-form")
    assert prog.kind == "closed-form" and not prog.lower_bounded
