"""Backends: adapters with one signature, ``solve(program, settings) -> RawResult``.

================  =========================================  ==========================================
name              adapter                                    solves
================  =========================================  ==========================================
``numpy``         :class:`.numpy_.NumpyBackend`              closed forms (``pinv``, ``pinv-augmented``)
``<cvxpy name>``  :class:`.cvxpy_.CvxpyBackend`              QP, LP, and MIQP / MILP where the solver can
``qpsolvers:<n>`` :class:`.qpsolvers_.QpsolversBackend`      QP, LP (QP only for quadprog and ECOS)
``exact``         (the exact engine, :mod:`eomopt.exact`)    see below
================  =========================================  ==========================================

Each adapter declares its capabilities as
:class:`~eomopt.solvers.backends.base.ProgramClass` es, checked against the
:class:`~eomopt.formulations.program.ProgramShape` of a formulation when a ForceSolver is
made, and of each reduced program when it is solved.

The ``exact`` slot. The exact batched engine lands as its own package; its adapter is one
more :class:`~eomopt.solvers.backends.base.Backend` subclass and one more entry of
:data:`eomopt.solvers.registry.BACKENDS`, nothing else changes. It declares::

    capabilities = (
        ProgramClass({"qp", "lp"}, max_vars=6, max_eq=3, inequalities=False, separable_only=True),
        ProgramClass({"qp"}, max_vars=6, max_eq=0, inequalities=False),  # bound-constrained least squares (nnls)
    )

that is: separable QPs (diagonal P = RᵀR: l2, activation, elastic) and LPs (l1) with at
most 3 equality rows and 6 variables, and bound-constrained least squares; it receives
the same reduced, scaled Program as every backend (so it never sees an inactive muscle or
a unit), returns x with its KKT multipliers as :class:`~eomopt.solvers.raw.Duals`, and
the engine certifies its answer like any other's.
"""
