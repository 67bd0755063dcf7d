"""The packed per-case arrays every kernel works on (row indices, in one place).

Every array argument of a call that is not inlined costs numba's calling convention a few
words (and, with reference counting, an atomic operation each, which the internal kernels
are compiled without: :func:`eomopt.exact.jit.jit`); a kernel with thirty work arrays
spends more time on that than on its arithmetic. So one case lives in three arrays, and
kernels take row offsets into them:

* ``D`` (:data:`D_ROWS` × 6, float): the normalised problem (:mod:`eomopt.exact.scaling`):
  rows ``D_A`` … ``D_A+2`` the matrix A, row ``D_B`` the target b (columns 0–2) and a warm
  multiplier (columns 3–5), ``D_L`` / ``D_U`` the bounds, ``D_P`` / ``D_Q`` the objective
  (½ p x² + q x; q holds the l1 weights), ``D_EPS`` the nnls tie-break, ``D_ZERO`` a row
  of zeros and ``D_NRM`` the column norms ‖a_i‖.
* ``W`` (:data:`W_ROWS` × 12, float): outputs (rows ``W_X``: x, ``W_LAM``: λ in columns
  0–2 and the Farkas y in 3–5, ``W_FIG``: the five KKT figures) and work rows.
* ``IW`` (:data:`IW_ROWS` × 12, int): integer work (exponents, permutations, events).

The active muscles are a bit mask ``am`` (bit i set: muscle i may pull), a scalar.
"""

from __future__ import annotations

import numpy as np

from eomopt.exact.jit import jit

# --- D: the normalised problem -----------------------------------------------------------
D_A, D_B, D_L, D_U, D_P, D_Q, D_EPS, D_ZERO, D_NRM = 0, 3, 4, 5, 6, 7, 8, 9, 10
D_ROWS = 11

# --- W: outputs and work ------------------------------------------------------------------
W_X, W_LAM, W_FIG = 0, 1, 2
W_AT = 3        # rows 3-5: working (possibly rotated) matrix
W_BT = 6        # working target (cols 0-2)
W_Q = 7         # rows 7-9: orthonormal basis of the span of the active columns
W_XT, W_XE = 10, 11
W_LT = 12       # cols 0-2 λ̃, 3-5 a trial λ̃, 6-8 a spare 3-vector
W_FIG2 = 13
W_EVT = 14      # event times of the line search (12)
W_PC = 15       # rows 15-26: per-column products of the QP
W_K = 27        # rows 27-35: a 9 × 9 system
W_RK, W_SK = 36, 37
W_N = 38        # rows 38-43: tilt equations (6 × 3)
W_RHS, W_W3 = 44, 45
W_AUG = 46      # rows 46-54: least-squares matrix (9 × 6)
W_LRHS, W_Z = 55, 56
W_R = 57        # rows 57-65: its QR factor
W_QTB, W_RES = 66, 67
W_ROWS = 68

# --- IW: integer work ------------------------------------------------------------------
IW_EV, IW_PERM, IW_FIDX, IW_STATE, IW_E, IW_K = 0, 1, 2, 3, 4, 5
IW_ROWS = 6


@jit(allocates=True)
def new_work():
    """(D, W, IW) for one thread."""
    return np.zeros((D_ROWS, 6)), np.zeros((W_ROWS, 12)), np.zeros((IW_ROWS, 12), dtype=np.int64)
