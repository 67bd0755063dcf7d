"""Shared fixtures: the bundled anatomies, the installed QP solvers and sweep-spec files."""

import textwrap
from pathlib import Path

import pytest

from eomopt.model import load_problem
from eomopt.solvers.registry import available_solvers

BUNDLED = ("kim2020", "seekid", "volkmann")

#: QP solvers the l2 agreement tests run over, when installed.
QP_SOLVERS = [s for s in ("clarabel", "exact", "qpsolvers:daqp", "qpsolvers:quadprog", "qpsolvers:piqp",
                          "qpsolvers:proxqp", "qpsolvers:osqp", "osqp", "piqp", "qpsolvers:clarabel")
              if s in available_solvers()]


@pytest.fixture(scope="session")
def kim():
    """The paper's data set (kim2020)."""
    return load_problem("kim2020")


@pytest.fixture(scope="session", params=BUNDLED)
def anatomy(request):
    """Each bundled anatomy in turn."""
    return load_problem(request.param)


def write_spec(folder, text: str, name: str = "spec.toml") -> Path:
    """Write a sweep spec's TOML ``text`` (dedented) to ``folder / name``; return the path."""
    path = Path(folder) / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path

