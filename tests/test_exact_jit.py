"""eomopt.exact.jit: the entry points' cache stamp (kernels only), its verification, the compile notice.

Each case runs a two-module toy engine (a kernel module and an entry-point module built with
eomopt's own decorators) in fresh processes against a private NUMBA_CACHE_DIR, so what is
tested is exactly what a later CLI process sees, in about a second per process.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

KERNEL = '''
from eomopt.exact.jit import jit

SCALE = 2.0


@jit
def twice(x):
    """A kernel in another module than the entry point."""
    return SCALE * x
'''

ENTRY = '''
from eomopt.exact.jit import entry
from toy_kernel import twice


def wrapper(x):
    """The Python wrapper (v1)."""
    return run(x)


@entry(about="1 s")
def run(x):
    return twice(x) + 1.0
'''

RUN = textwrap.dedent('''
    import logging, sys
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    import toy_entry
    print(toy_entry.wrapper(3.0))
''')


@pytest.fixture()
def toy(tmp_path):
    """Write the toy engine; return a function running it in a fresh process: (answer, stderr)."""
    (tmp_path / "toy_kernel.py").write_text(KERNEL)
    (tmp_path / "toy_entry.py").write_text(ENTRY)
    cache = tmp_path / "cache"

    def run():
        env = {"NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin",
               "EOMOPT_NUMBA_CACHE": "1", "HOME": str(tmp_path)}
        r = subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True, env=env,
                           cwd=str(Path(__file__).resolve().parents[1]), timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        return float(r.stdout.split()[-1]), r.stderr

    run.dir = tmp_path
    run.cache = cache
    return run


def _compiles(stderr: str) -> int:
    return stderr.count("compiling the exact engine's run")


def test_first_run_announces_the_compile_and_the_second_loads_the_cache(toy):
    """A cold run says it compiles (INFO on eomopt.progress, with the expected time); a warm one is silent."""
    answer, err = toy()
    assert answer == 7.0
    assert _compiles(err) == 1 and "INFO eomopt.progress" in err and "about 1 s" in err
    answer, err = toy()
    assert answer == 7.0 and _compiles(err) == 0 and "WARNING" not in err


def test_wrapper_docstring_edit_does_not_recompile(toy):
    """Editing a wrapper's docstring (lines shift above the entry point) keeps the cache."""
    toy()
    path = toy.dir / "toy_entry.py"
    path.write_text(path.read_text().replace('"""The Python wrapper (v1)."""',
                                             '"""The Python wrapper (v2).\n\n    More text.\n    """'))
    answer, err = toy()
    assert answer == 7.0 and _compiles(err) == 0


@pytest.mark.parametrize("old, new, expected", [
    ("return SCALE * x", "return SCALE * x + 0.5", 7.5),   # a kernel's body in another module
    ("SCALE = 2.0", "SCALE = 3.0", 10.0),                   # a constant the kernel reads
])
def test_changed_kernel_source_recompiles(toy, old, new, expected):
    """A change in a kernel the entry point reaches (in another module) recompiles: no stale machine code."""
    toy()
    path = toy.dir / "toy_kernel.py"
    path.write_text(path.read_text().replace(old, new))
    answer, err = toy()
    assert answer == expected and _compiles(err) == 1


@pytest.mark.parametrize("pattern", ["*.nbc", "*.nbi"])
def test_damaged_cache_is_detected_recompiled_and_repaired(toy, pattern):
    """Truncated cache files give a warning and a recompile with the right answer, then a clean cache."""
    toy()
    files = sorted(toy.cache.rglob(pattern))
    assert files, f"no {pattern} written"
    for f in files:
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 2])
    answer, err = toy()
    assert answer == 7.0
    assert "does not verify" in err and "WARNING" in err and _compiles(err) == 1
    answer, err = toy()
    assert answer == 7.0 and _compiles(err) == 0 and "WARNING" not in err


def test_flipped_byte_in_cached_code_is_not_used(toy):
    """A cache file of the right length with one byte changed fails its digest (never loaded)."""
    toy()
    (f,) = sorted(toy.cache.rglob("*.nbc"))
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    answer, err = toy()
    assert answer == 7.0 and "digest mismatch" in err and _compiles(err) == 1


def test_engine_entry_points_are_stamped_by_their_kernels():
    """The engine's stamps reach the solver kernels of every module, and no Python wrapper."""
    from eomopt.exact import jit
    from eomopt.exact.drivers import solve_cases
    from eomopt.exact.search import search_cases

    reached = jit.reached_kernels(solve_cases.py_func)
    for name in ("eomopt.exact.qp.qp_case", "eomopt.exact.lp.lp_case", "eomopt.exact.lsq.bvls",
                 "eomopt.exact.drivers.solve_cases"):
        assert name in reached
    assert "eomopt.exact.batch.solve_batch" not in reached
    assert "eomopt.exact.search._margin" in jit.reached_kernels(search_cases.py_func)
    assert jit.kernel_digest(solve_cases.py_func) != jit.kernel_digest(search_cases.py_func)
