"""The exact batched engine (issue 9): every case solved exactly, certified, in microseconds.

A pure array kernel: stacked arrays and a formulation's kernel code and parameters in
(``formulation.kernel`` and ``formulation.kernel_params()``, see
:mod:`eomopt.formulations.base`), raw forces, multipliers, certificates and Farkas vectors
out. It imports nothing of eomopt but :mod:`eomopt.errors`, :mod:`eomopt.arrays` and :mod:`eomopt.checks`, and
calls no other solver: a case it cannot certify is handed on by the solver layer
(:class:`eomopt.solvers.engine.ForceSolver`, option ``fallback``). Modules, bottom up:

* :mod:`~eomopt.exact.jit` — the numba decorators, and the on-disk cache of the entry points;
* :mod:`~eomopt.exact.layout` — the packed per-case arrays the kernels work on;
* :mod:`~eomopt.exact.validate` — input checks (InputError naming the argument and case);
* :mod:`~eomopt.exact.scaling` — per-case power-of-two scaling (overflow-safe, exact);
* :mod:`~eomopt.exact.linalg` — 3×3 and tiny dense solves;
* :mod:`~eomopt.exact.certify` — KKT figures, Farkas certificates and their checks;
* :mod:`~eomopt.exact.lsq` — bounded least squares (nnls, and the infeasibility proofs);
* :mod:`~eomopt.exact.qp` — the separable QP (l2, activation, elastic): dual Newton;
* :mod:`~eomopt.exact.lp` — the l1 LP by enumeration of bases (and elastic with a dominant ρ);
* :mod:`~eomopt.exact.drivers` — the compiled loops over cases;
* :mod:`~eomopt.exact.parallel` — chunks on threads;
* :mod:`~eomopt.exact.batch` — :func:`solve_batch`, :func:`solve_one`, :class:`BatchResult`;
* :mod:`~eomopt.exact.search` — the 63-subset balance search for many targets at once.

Importing this package imports numba (about 0.2 s) but compiles nothing. The entry points
(the batch drivers and the search) are cached on disk (:mod:`~eomopt.exact.jit`): later
processes load them in about 0.2 s. Before they are compiled, small work (the first few
hundred cases, the first few search targets of a process) is answered by the same kernels
interpreted; beyond that they compile, once, announced on the terminal (the measured times
are in ``reports/benchmarks-exact.md``).
"""

from eomopt.exact.batch import FORMULATIONS, METHOD_NAMES, BatchResult, kernel_of, solve_batch, solve_one
from eomopt.exact.drivers import STATUS_NAMES

__all__ = ["FORMULATIONS", "METHOD_NAMES", "STATUS_NAMES", "BatchResult", "kernel_of", "solve_batch",
           "solve_one"]
