"""The built wheel works on its own: bundled problems and sweep specs ship as package data.

The test copies the sources to a scratch folder (so that the build leaves nothing in the
repository), builds a wheel with ``pip wheel --no-deps``, installs it with ``pip install
--no-deps --target`` and runs ``eomopt solve --problem kim2020`` and a bundled sweep spec
by name in ``python -I -S``: no site processing (so the editable install's finder is not
installed), no PYTHONPATH, no current folder; ``sys.path`` holds only the installed wheel,
the standard library and the dependencies' site-packages.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import json, sys
target, *deps = sys.argv[1:]
sys.path[:0] = [target]
sys.path += deps
import eomopt
from eomopt.cli.main import main
from eomopt.model.problem_file import PROBLEMS_DIR, load_problem
finders = [f"{type(f).__module__}.{getattr(f, '__name__', type(f).__name__)}" for f in sys.meta_path]
solve = main(["solve", "--problem", "kim2020", "--motion", "adduction"])
sweep = main(["sweep", "example", "--output", "example.csv", "--workers", "1", "--no-progress"])
print(json.dumps({"eomopt": eomopt.__file__, "problems": str(PROBLEMS_DIR), "finders": finders,
                  "kim2020": load_problem("kim2020").source, "solve": solve, "sweep": sweep,
                  "sweeps": sorted(p.name for p in (PROBLEMS_DIR / "sweeps").glob("*.toml"))}))
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel built from a copy of the sources, installed into a folder of its own."""
    work = tmp_path_factory.mktemp("wheel")
    src = work / "src"
    src.mkdir()
    for name in ("eomopt", "problems"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    build = subprocess.run([*pip, "wheel", "--no-deps", str(src), "-w", str(work / "dist")], capture_output=True,
                           text=True, timeout=300)
    if build.returncode != 0 and "Could not find a version that satisfies" in build.stderr:
        pytest.skip("pip cannot fetch the build requirements (setuptools, wheel): no package index reachable")
    assert build.returncode == 0, build.stderr
    wheel = next((work / "dist").glob("eomopt-*.whl"))
    target = work / "site"
    inst = subprocess.run([*pip, "install", "--no-deps", "--target", str(target), str(wheel)], capture_output=True,
                          text=True, timeout=300)
    assert inst.returncode == 0, inst.stderr
    return work, wheel, target


def test_wheel_carries_the_bundled_problems_and_specs(installed):
    """The wheel holds problems/*.toml, sweeps/*.toml and every file of opensim/ under eomopt/problems/."""
    import zipfile

    _, wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for p in (ROOT / "problems").glob("*.toml"):
        assert f"eomopt/problems/{p.name}" in names
    for p in (ROOT / "problems" / "sweeps").glob("*.toml"):
        assert f"eomopt/problems/sweeps/{p.name}" in names
    for p in (ROOT / "problems" / "opensim").rglob("*"):
        if p.is_file():
            assert f"eomopt/problems/{p.relative_to(ROOT / 'problems').as_posix()}" in names


def test_installed_wheel_solves_kim2020_and_runs_a_bundled_sweep(installed):
    """From the installed wheel alone, `solve --problem kim2020` and `sweep example` work."""
    work, _, target = installed
    run = work / "run"
    run.mkdir()
    deps = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", SCRIPT, str(target), *deps], capture_output=True,
                          text=True, cwd=run, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["eomopt"].startswith(str(target)) and out["problems"].startswith(str(target))
    assert out["kim2020"].startswith(str(target)) and not out["kim2020"].startswith(str(ROOT))
    assert not any("editable" in f.lower() for f in out["finders"]), out["finders"]
    assert out["solve"] == 0 and out["sweep"] == 0
    assert "example.toml" in out["sweeps"] and (run / "example.csv").exists()
    assert "adduction" in proc.stdout and "optimal" in proc.stdout
