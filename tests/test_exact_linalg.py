"""Tests of eomopt.exact.linalg (small dense solves), eomopt.exact.parallel and eomopt.exact.jit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eomopt.exact import linalg
from eomopt.exact.layout import D_A, W_Q, new_work
from eomopt.exact.parallel import run_chunks


def test_sym3_solve_matches_numpy():
    """The adjugate solve of an SPD 3×3 system agrees with numpy to rounding × condition."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        C = rng.normal(size=(3, 4))
        M, b = C @ C.T, rng.normal(size=3)
        ok, *x = linalg.sym3_solve(M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2], *b, 1e-14)
        ref = np.linalg.solve(M, b)
        assert ok and np.abs(np.array(x) - ref).max() <= 1e-13 * np.linalg.cond(M) * np.abs(ref).max()


def test_sym3_solve_flags_rank_two():
    """A Gram matrix of two columns (rank 2) is reported singular."""
    C = np.array([[1.0, 0.2, 0.3], [0.1, 1.0, -0.4]]).T
    M = C @ C.T
    ok, *_ = linalg.sym3_solve(M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2], 1.0, 1.0, 1.0, 1e-14)
    assert not ok


@pytest.mark.parametrize("n", [1, 2, 3])
def test_inverse_small(n):
    """The adjugate inverse of a 1–3 square block is the inverse; a singular block is refused."""
    rng = np.random.default_rng(n)
    _, W, _ = new_work()
    B = rng.normal(size=(n, n))
    W[0:n, 0:n] = B
    assert linalg.inverse_small(n, W, 0, 0, 10, 0, 1e-13)
    np.testing.assert_allclose(W[10:10 + n, 0:n] @ B, np.eye(n), atol=1e-12)
    W[0:n, 0:n] = np.outer(np.ones(n), np.arange(1, n + 1)) if n > 1 else 0.0
    assert not linalg.inverse_small(n, W, 0, 0, 10, 0, 1e-13)


def test_lstsq_small_matches_numpy_full_and_deficient_rank():
    """Householder least squares: numpy's solution for full rank, a basic solution with the same residual otherwise."""
    rng = np.random.default_rng(2)
    _, W, IW = new_work()
    for m, k, rank in ((9, 6, 6), (3, 3, 3), (3, 5, 3), (6, 3, 2)):
        A = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, k))
        b = rng.normal(size=m)
        W[46:46 + m, 0:k] = A
        W[55, 0:m] = b
        r = linalg.lstsq_small(m, k, W, 46, 55, 56, 57, 66, IW, 1, 1e-12)
        x = W[56, 0:k]
        ref = np.linalg.lstsq(A, b, rcond=None)[0]
        assert r == rank
        np.testing.assert_allclose(np.linalg.norm(A @ x - b), np.linalg.norm(A @ ref - b), rtol=1e-10, atol=1e-12)


def test_lu_solve_matches_numpy():
    """LU with partial pivoting on a 9×9 KKT-like system agrees with numpy."""
    rng = np.random.default_rng(3)
    _, W, _ = new_work()
    K, r = rng.normal(size=(9, 9)), rng.normal(size=9)
    W[27:36, 0:9], W[36, 0:9] = K, r
    assert linalg.lu_solve(9, W, 27, 36, 37, 1e-15)
    np.testing.assert_allclose(W[37, 0:9], np.linalg.solve(K, r), rtol=1e-10)


@pytest.mark.parametrize("columns,rank", [
    ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], 3),
    ([[1, 0, 0], [2, 0, 0], [0, 1, 0]], 2),       # parallel columns
    ([[1, 1, 0], [1, 1, 0], [-1, -1, 0]], 1),      # identical and opposite
    ([[0, 0, 0], [0, 0, 0], [0, 0, 0]], 0),        # zero columns
])
def test_range_basis_rank_and_orthonormality(columns, rank):
    """range_basis finds the rank of the active columns and an orthonormal Q spanning them."""
    D, W, _ = new_work()
    D[D_A:D_A + 3, 0:3] = np.array(columns, dtype=float).T
    r = linalg.range_basis(D, 0b111, W, 1e-12)
    Q = W[W_Q:W_Q + 3, 0:3]
    assert r == rank
    np.testing.assert_allclose(Q.T @ Q, np.eye(3), atol=1e-14)
    A = D[D_A:D_A + 3, 0:3]
    if r:
        P = Q[:, :r] @ Q[:, :r].T
        np.testing.assert_allclose(P @ A, A, atol=1e-14)


def test_run_chunks_covers_every_case_once():
    """Chunks on threads cover [0, n) exactly once, whatever the thread count."""
    from eomopt.exact.jit import jit

    @jit
    def mark(start, stop, out):
        for c in range(start, stop):
            out[c] += 1

    for threads in (1, 2, 3):
        out = np.zeros(10_007, dtype=np.int64)
        run_chunks(mark, len(out), (out,), threads, min_parallel=16)
        assert np.all(out == 1)


@pytest.mark.parametrize("setup", [
    "import os; os.environ['EOMOPT_NUMBA_CACHE'] = '0'",
    # no writable cache directory anywhere: every numba cache locator fails
    "import numba.core.caching as c\n"
    "def no(self): raise OSError('read-only')\n"
    "c._CacheLocator.ensure_cache_path = no",
])
def test_entry_points_fall_back_to_in_process_compilation(setup):
    """Without a usable on-disk cache the engine still imports, with uncached entry points."""
    code = (setup + "\nfrom eomopt.exact.drivers import solve_cases\nfrom eomopt.exact.search import search_cases\n"
            "print(type(solve_cases._cache).__name__, type(search_cases._cache).__name__)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=str(Path(__file__).resolve().parents[1]), timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["NullCache", "NullCache"]


def test_cache_stamp_is_the_digest_of_the_reached_kernels():
    """The batch driver's cache file is the verified one, stamped with its kernels' digest (tests/test_exact_jit.py)."""
    from eomopt.exact import jit
    from eomopt.exact.drivers import solve_cases

    cache = getattr(solve_cases, "_cache", None)
    if not (jit.caching_enabled() and hasattr(cache, "_cache_file")):
        pytest.skip("on-disk cache disabled in this environment")
    assert isinstance(cache._cache_file, jit.VerifiedCacheFile)
    assert cache._cache_file._source_stamp == jit.kernel_digest(solve_cases.py_func)
