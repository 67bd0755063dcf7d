"""eomopt.exact.jit: the entry points' cache stamp (kernels only), its verification, the compile notice.

Each case runs a two-module toy engine (a kernel module and an entry-point module built with
eomopt's own decorators) in fresh processes against a private NUMBA_CACHE_DIR, so what is
tested is exactly what a later CLI process sees, in about a second per process. The toy's cold
run is made once per module and its folder restored before each case (:func:`toy`).
"""

from __future__ import annotations

import shutil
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


def _toy_runner(folder: Path):
    """A function running the toy engine of ``folder`` in a fresh process: (answer, stderr)."""
    cache = folder / "cache"

    def run():
        env = {"NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(folder), "PATH": "/usr/bin:/bin",
               "EOMOPT_NUMBA_CACHE": "1", "HOME": str(folder)}
        r = subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True, env=env,
                           cwd=str(Path(__file__).resolve().parents[1]), timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        return float(r.stdout.split()[-1]), r.stderr

    run.dir = folder
    run.cache = cache
    return run


@pytest.fixture(scope="module")
def cold_toy(tmp_path_factory):
    """The toy engine's folder after its first (cold) run, a copy of it, and that run's (answer, stderr).

    numba's cache names the source files by their full path, so every test runs the toy in this one folder,
    restored from the copy first (:func:`toy`): the cold run is made once, not once per test."""
    folder = tmp_path_factory.mktemp("toy")
    (folder / "toy_kernel.py").write_text(KERNEL)
    (folder / "toy_entry.py").write_text(ENTRY)
    first = _toy_runner(folder)()
    pristine = tmp_path_factory.mktemp("toy-pristine") / "toy"
    shutil.copytree(folder, pristine, ignore=shutil.ignore_patterns("__pycache__"))
    return folder, pristine, first


@pytest.fixture()
def toy(cold_toy):
    """The toy engine with a warm cache (its cold run done, ``run.cold``): a function running it in a fresh
    process, (answer, stderr)."""
    folder, pristine, first = cold_toy
    shutil.rmtree(folder)
    shutil.copytree(pristine, folder)
    run = _toy_runner(folder)
    run.cold = first
    return run


def _compiles(stderr: str) -> int:
    return stderr.count("compiling the exact engine's run")


def test_first_run_announces_the_compile_and_the_second_loads_the_cache(toy):
    """A cold run says it compiles (INFO on eomopt.progress, with the expected time); a warm one is silent."""
    answer, err = toy.cold
    assert answer == 7.0
    assert _compiles(err) == 1 and "INFO eomopt.progress" in err and "about 1 s" in err
    answer, err = toy()
    assert answer == 7.0 and _compiles(err) == 0 and "WARNING" not in err


def test_wrapper_docstring_edit_does_not_recompile(toy):
    """Editing a wrapper's docstring (lines shift above the entry point) keeps the cache."""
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
    path = toy.dir / "toy_kernel.py"
    path.write_text(path.read_text().replace(old, new))
    answer, err = toy()
    assert answer == expected and _compiles(err) == 1


@pytest.mark.parametrize("pattern", ["*.nbc", "*.nbi"])
def test_damaged_cache_is_detected_recompiled_and_repaired(toy, pattern):
    """Truncated cache files give a warning and a recompile with the right answer, then a clean cache."""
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


TWIN_ENTRY = '''
from eomopt.exact.jit import entry, runner
from toy_kernel import twice


@entry(about="1 s", interpret=2)
def run(x):
    return twice(x) + 1.0


def call(x, n):
    """n cases' worth of work through the runner (the toy's one answer either way)."""
    return runner(run, n, (x,))(x)
'''

RUN_TWIN = textwrap.dedent('''
    import logging, sys
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    import toy_twin
    first = [toy_twin.call(3.0, 1) for _ in range(2)]
    print("compiled after the budget's cases:", len(toy_twin.run.overloads), flush=True)
    print(first, toy_twin.call(3.0, 1), len(toy_twin.run.overloads))
''')


def _run_twin(tmp_path):
    (tmp_path / "toy_kernel.py").write_text(KERNEL)
    (tmp_path / "toy_twin.py").write_text(TWIN_ENTRY)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin",
           "EOMOPT_NUMBA_CACHE": "1", "HOME": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", RUN_TWIN], capture_output=True, text=True, env=env,
                       cwd=str(Path(__file__).resolve().parents[1]), timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout.splitlines(), r.stderr


@pytest.fixture(scope="module")
def twin(tmp_path_factory):
    """The twin toy's folder and its first (cold) run's (stdout lines, stderr)."""
    folder = tmp_path_factory.mktemp("twin")
    return folder, _run_twin(folder)


def test_small_work_before_the_compile_is_interpreted_then_the_budget_compiles(twin):
    """Cold: the first cases (within the budget) are answered without compiling; the next compiles, announced."""
    _, (out, err) = twin
    assert out[0].endswith(": 0")  # two interpreted calls compiled nothing
    assert out[1] == "[7.0, 7.0] 7.0 1"
    assert _compiles(err) == 1


def test_cached_entry_point_is_used_even_for_small_work(twin):
    """Warm (after the cold run): the runner loads the cached machine code instead of interpreting, and nothing
    compiles."""
    folder, _ = twin
    out, err = _run_twin(folder)
    assert out[0].endswith(": 1") and _compiles(err) == 0 and "WARNING" not in err


def _fuzz_cases(n, seed=18):
    """n problems on kim2020 geometry: random orientations, column scalings, torques, Hill bounds, masks."""
    import numpy as np

    import eomopt
    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.paths import muscle_geometry

    rng = np.random.default_rng(seed)
    model = eomopt.load_problem("kim2020")
    G, T = np.empty((n, 3, 6)), np.empty((n, 3))
    lower, upper = np.zeros((n, 6)), np.full((n, 6), np.inf)
    active = np.ones((n, 6), dtype=bool)
    for c in range(n):
        geom = muscle_geometry(model, tuple(rng.uniform(-25, 25, 3) * (1, 1, 0.2)))
        G[c] = geom.G * rng.uniform(0.6, 1.6, 6)
        d = rng.normal(size=3)
        T[c] = d / np.linalg.norm(d) * 1.5e-5 * 10.0 ** rng.uniform(-1, 1)
        if c % 3 == 1:
            hb = hill_bounds(model, lengths=geom.lengths)
            lower[c], upper[c] = hb.lower, hb.upper
        if c % 5 == 2:
            active[c, rng.integers(6)] = False
    return G, T, lower, upper, active


@pytest.mark.parametrize("formulation", ["l2", "activation", "elastic", "l1", "nnls"])
def test_interpreted_drivers_give_the_compiled_bytes(formulation):
    """The interpreted twin of solve_cases writes exactly the compiled engine's outputs (same float operations)."""
    import numpy as np

    from eomopt.exact import batch, jit
    from eomopt.exact.drivers import solve_cases
    from eomopt.exact.validate import validated

    from eomopt.formulations import get_formulation

    G, T, lower, upper, active = _fuzz_cases(40)
    code, _, weights, rho, _ = batch.kernel_of(get_formulation(formulation))
    arrays = validated(G, T, lower, upper, active, None, weights, rho)
    compiled, twin = batch._outputs(40), batch._outputs(40)
    for out, kernel in ((compiled, solve_cases), (twin, jit.interpreted(solve_cases))):
        args = (code, 1e-9, *arrays, out["forces"], out["objective"], out["multipliers"], out["status"],
                out["certified"], out["figures"], out["farkas"], out["farkas_gap"], out["residual"], out["steps"],
                out["method"])
        with np.errstate(all="ignore"):
            kernel(0, 40, *args)
    for name in compiled:
        assert compiled[name].tobytes() == twin[name].tobytes(), name
    assert (compiled["status"] == 0).sum() >= 20


@pytest.mark.parametrize("hill", [False, True])
def test_interpreted_search_gives_the_compiled_bytes(hill):
    """The interpreted twin of the 63-subset search writes exactly the compiled search's outputs."""
    import numpy as np

    from eomopt.exact import jit, search

    G, T, lower, upper, _ = _fuzz_cases(4, seed=5)
    bounds = dict(lower=lower, upper=upper) if hill else {}
    results = []
    real = search.run_chunks
    for kernel in (search.search_cases, jit.interpreted(search.search_cases)):
        def chunks(_, n, args, threads=None, min_parallel=0, kernel=kernel):
            with np.errstate(all="ignore"):
                kernel(0, n, *args)

        search.run_chunks = chunks
        try:
            results.append(search.search_batch(G, T, threads=1, **bounds))
        finally:
            search.run_chunks = real
    compiled, twin = results
    assert compiled.balanced.any()
    for name in ("balanced", "minimal", "status_code", "distance", "forces", "forces_l1", "cost_l2", "cost_l1",
                 "margin", "margin_arms", "residual", "certificate", "certificate_gap", "certificate_ok"):
        assert getattr(compiled, name).tobytes() == getattr(twin, name).tobytes(), name


def test_internal_kernels_count_no_references_unless_they_allocate():
    """Internal kernels compile without NRT (no atomic counts per call), the allocating ones and the entry points with it."""
    from eomopt.exact.drivers import solve_cases
    from eomopt.exact.layout import new_work
    from eomopt.exact.qp import qp_case

    assert qp_case.targetoptions["_nrt"] is False
    assert new_work.targetoptions["_nrt"] is True
    assert solve_cases.targetoptions.get("_nrt", True) is True


def test_stamp_covers_the_compile_options(monkeypatch):
    """A kernel compiled with other options (reference counting on) changes its entry point's stamp."""
    from eomopt.exact import jit
    from eomopt.exact.drivers import solve_cases
    from eomopt.exact.qp import qp_case

    before = jit.kernel_digest(solve_cases.py_func)
    monkeypatch.setitem(qp_case.targetoptions, "_nrt", True)
    assert jit.kernel_digest(solve_cases.py_func) != before
