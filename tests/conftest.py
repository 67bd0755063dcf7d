"""Shared fixtures (the bundled anatomies, the installed QP solvers, quiet solver logs, sweep-spec files) and three
session hooks: the exact engine compiled once before pytest-xdist's workers start, the tests sharing a module
fixture grouped on one worker, and a record of any solve run while the tests are collected (tests/test_suite.py
checks the last two)."""

import contextlib
import importlib
import logging
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from eomopt.model import load_problem
from eomopt.solvers.registry import available_solvers

BUNDLED = ("kim2020", "seekid", "volkmann")

#: EOMOPT_SLOW=1 runs the full grids of the agreement tests (and the README's slow commands); by default each
#: grid is cut to a spread that still visits every anatomy, motion, gaze and bound setting.
SLOW = os.environ.get("EOMOPT_SLOW") == "1"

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


@pytest.fixture
def quiet_solvers():
    """No log record below ERROR during the test (the solvers' warnings on the hard cases a test seeks out)."""
    logging.disable(logging.WARNING)
    yield
    logging.disable(logging.NOTSET)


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


# --- the session hooks -----------------------------------------------------------------------------------------
#: The solve entry points that must not run while the tests are collected (module, class or None, attribute).
SOLVE_ENTRY_POINTS = (("cvxpy", "Problem", "solve"), ("eomopt.solvers.engine", "ForceSolver", "solve"),
                      ("eomopt.solvers.engine", "ForceSolver", "solve_many"),
                      ("eomopt.analysis.search", "SubsetSearcher", "search"),
                      ("eomopt.analysis.simulate", None, "simulate"), ("qpsolvers", None, "solve_problem"))
#: Where the collection's record of solves is kept (a list of entry-point names).
COLLECTION_SOLVES = pytest.StashKey[list]()


@contextlib.contextmanager
def solver_calls():
    """Inside the block every entry point of :data:`SOLVE_ENTRY_POINTS` still works and is recorded: yields the
    list of the names called, in order; the originals are restored on exit."""
    calls, saved = [], []
    for module, owner, name in SOLVE_ENTRY_POINTS:
        target = importlib.import_module(module)
        if owner is not None:
            target = getattr(target, owner)
        original = vars(target)[name]
        what = f"{module}.{owner + '.' if owner else ''}{name}"

        def recording(*args, _real=getattr(target, name) if owner is None else original, _what=what, **kwargs):
            calls.append(_what)
            return _real(*args, **kwargs)
        saved.append((target, name, original))
        setattr(target, name, recording)
    try:
        yield calls
    finally:
        for target, name, original in saved:
            setattr(target, name, original)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """The tests that share a module-scoped fixture of their own module form one pytest-xdist group (mark
    ``xdist_group``; pyproject's ``--dist loadgroup`` sends a group to one worker): the fixture is set up once,
    not once on each worker (a quick benchmark run, the reproduce run, the wheel build)."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None or item.get_closest_marker("xdist_group") is not None:
            continue
        module = item.nodeid.split("::", 1)[0]
        if any(defs and defs[-1].scope == "module" and defs[-1].baseid == module
               for defs in (info.name2fixturedefs.get(name) for name in info.names_closure)):
            item.add_marker(pytest.mark.xdist_group(module))


@pytest.hookimpl(hookwrapper=True)
def pytest_collection(session):
    """Record the solves run while the test modules are imported and collected (there should be none: work
    belongs in tests, where it is timed and parallelised, not at import)."""
    with solver_calls() as calls:
        yield
    session.config.stash[COLLECTION_SOLVES] = list(calls)


#: Python run in a fresh process to compile one part of the exact engine into numba's disk cache.
_COMPILE = {
    "solver": """
import eomopt
from eomopt.exact import drivers, jit, solve_batch
jit.compiled_only(drivers.solve_cases, drivers.solve_one_packed)
p = eomopt.force_problem(eomopt.load_problem("kim2020"), motion="adduction")
solve_batch(p.G[None], p.torque[None], formulation="l2")
eomopt.ForceSolver("l2", "exact").solve(p)
""",
    "search": """
import eomopt
from eomopt.exact import jit, search
jit.compiled_only(search.search_cases)
p = eomopt.force_problem(eomopt.load_problem("kim2020"), motion="adduction")
search.search_batch(p.G[None], p.torque[None])
""",
}


def pytest_configure(config):
    """Under pytest-xdist (``-n 2``), compile the exact engine once, in two processes side by side, before the
    workers start: otherwise every worker compiles the same kernels at the same time (a fresh clone has no
    numba cache). A warm cache makes this a few seconds; a failure here only means the tests compile it."""
    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not isinstance(workers, int) or workers < 2 or config.option.collectonly:
        return
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True) for code in _COMPILE.values()]
    for part, proc in zip(_COMPILE, procs):
        _, err = proc.communicate(timeout=900)
        if proc.returncode != 0:
            sys.stderr.write(f"conftest: compiling the exact engine's {part} failed (the tests will compile it): "
                             f"{err[-500:]}\n")
