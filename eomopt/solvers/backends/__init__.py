"""Backends: adapters with one signature, ``solve(program, settings) -> RawResult``.

================  =========================================  ==========================================
name              adapter                                    solves
================  =========================================  ==========================================
``numpy``         :class:`.numpy_.NumpyBackend`              closed forms (``pinv``, ``pinv-augmented``)
``<cvxpy name>``  :class:`.cvxpy_.CvxpyBackend`              QP, LP, and MIQP / MILP where the solver can
``qpsolvers:<n>`` :class:`.qpsolvers_.QpsolversBackend`      QP, LP (QP only for quadprog and ECOS)
``exact``         :class:`.exact_.ExactBackend`              l2, activation, elastic, l1, nnls (below)
================  =========================================  ==========================================

Each adapter declares its capabilities as
:class:`~eomopt.solvers.backends.base.ProgramClass` es, checked against the
:class:`~eomopt.formulations.program.ProgramShape` of a formulation when a ForceSolver is
made, and of each reduced program when it is solved.

The ``exact`` backend, the exact batched engine (:mod:`eomopt.exact`) one program at a
time. It declares::

    capabilities = (
        ProgramClass({"qp", "lp"}, max_vars=6, max_eq=3, inequalities=False, separable_only=True),
        ProgramClass({"qp"}, max_vars=6, max_eq=0, inequalities=False),  # bound-constrained least squares (nnls)
    )

that is: separable QPs (diagonal P = RᵀR: l2, activation, elastic) and LPs (l1) with at
most 3 equality rows and 6 variables, and bound-constrained least squares, of a
formulation that declares an exact kernel (``formulation.kernel``; others are refused by
:meth:`~eomopt.solvers.backends.base.Backend.refuses_formulation`). The ForceSolver binds
the formulation's kernel code and parameters to it
(:meth:`~eomopt.solvers.backends.base.Backend.for_formulation`); it receives the same
reduced, scaled Program as every backend (so it never sees an inactive muscle or a unit),
reads the engine's arrays from it in the layout of that code (and refuses, with the
reason, a program not in that layout, such as a negative lower bound), returns x with its
KKT multipliers as :class:`~eomopt.solvers.raw.Duals`, and the ForceSolver certifies its
answer like any other's (:mod:`.exact_`).
"""
