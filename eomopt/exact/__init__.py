"""The exact batched engine (issue 9): every case solved exactly, certified, in microseconds.

Arrays in, arrays out; nothing here builds a ForceProblem unless a case has to fall back
to the general path. Modules, bottom up:

* :mod:`~eomopt.exact.jit` — the one numba decorator (and why no on-disk cache);
* :mod:`~eomopt.exact.scaling` — per-case power-of-two scaling (overflow-safe, exact);
* :mod:`~eomopt.exact.linalg` — 3×3 and tiny dense solves;
* :mod:`~eomopt.exact.certify` — KKT figures, Farkas certificates and their checks;
* :mod:`~eomopt.exact.lsq` — bounded least squares (nnls, and the infeasibility proofs);
* :mod:`~eomopt.exact.qp` — the separable QP (l2, activation, elastic): dual Newton;
* :mod:`~eomopt.exact.lp` — the l1 LP by enumeration of bases;
* :mod:`~eomopt.exact.drivers` — the compiled loops over cases;
* :mod:`~eomopt.exact.parallel` — chunks on threads;
* :mod:`~eomopt.exact.batch` — :func:`solve_batch`, :func:`solve_one`, :class:`BatchResult`;
* :mod:`~eomopt.exact.search` — the 63-subset balance search for many targets at once.

Importing this package imports numba (about 0.3 s) but compiles nothing: each kernel
is compiled at its first call in a process (see ``benchmarks/bench_exact.py``).
"""

from eomopt.exact.batch import FORMULATIONS, METHOD_NAMES, BatchResult, CaseResult, solve_batch, solve_one
from eomopt.exact.drivers import STATUS_NAMES

__all__ = ["FORMULATIONS", "METHOD_NAMES", "STATUS_NAMES", "BatchResult", "CaseResult", "solve_batch", "solve_one"]
