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



def sweep_payload(spec) -> dict:
    """The payload a sweep worker gets for ``spec``: the spec, its fingerprint, schema and models."""
    from eomopt.analysis.sweep.runner import SweepSchema

    return {"spec": spec, "fingerprint": spec.fingerprint(), "schema": SweepSchema.of(spec),
            "models": [load_problem(p) for p in spec.problems]}


def sweep_items(payload) -> list:
    """Every case of the payload's spec, resolved (keys with its magnitude, its model) as a worker gets it."""
    from eomopt.analysis.sweep import expand, tasks
    from eomopt.analysis.sweep.cases import case_keys

    spec = payload["spec"]
    out = []
    for case in expand(spec):
        _, magnitude = tasks.target_of(spec, case, payload["models"][case.problem])
        out.append(tasks.Resolved(case, case_keys(spec, case, magnitude_Nm=magnitude),
                                  tasks.model_of(payload, case.problem, case.sample)))
    return out
