"""The test suite itself: collecting it runs no solver (work happens in tests, not at import)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

GUARD = '''
"""pytest plugin: any solve during collection is an error."""


def _forbid(what):
    def refuse(*args, **kwargs):
        raise RuntimeError(f"{what} called while pytest collects the tests")
    return refuse


def pytest_configure(config):
    import importlib

    for module, owner, name in [("cvxpy", "Problem", "solve"), ("eomopt.solvers.engine", "ForceSolver", "solve"),
                                ("eomopt.solvers.engine", "ForceSolver", "solve_many"),
                                ("eomopt.analysis.search", "SubsetSearcher", "search"),
                                ("eomopt.analysis.simulate", None, "simulate"),
                                ("qpsolvers", None, "solve_problem")]:
        target = importlib.import_module(module)
        if owner is not None:
            target = getattr(target, owner)
        setattr(target, name, _forbid(f"{module}.{owner + '.' if owner else ''}{name}"))
'''


def test_collection_runs_no_solver(tmp_path):
    """`pytest --collect-only` with every solve entry point replaced by an error collects all tests cleanly."""
    (tmp_path / "collect_guard.py").write_text(GUARD, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    proc = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "collect_guard",
                           "-p", "no:cacheprovider", str(ROOT / "tests")], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "error" not in proc.stdout.lower().split("\n")[-2]
