"""Small dense linear algebra for the kernels (3×3 systems, bases, tiny least squares).

Everything works in place on rows of the packed arrays of :mod:`eomopt.exact.layout`
(sizes of at most 9 × 6), without allocation. Singularity is decided *relative* to the
size of the data (``tol`` arguments), never by an absolute threshold: the kernels work
in normalised units (:mod:`eomopt.exact.scaling`).
"""

from __future__ import annotations

import math

from eomopt.exact.jit import jit
from eomopt.exact.layout import D_A, D_B, W_AT, W_BT, W_Q


@jit
def sym3_solve(m00, m01, m02, m11, m12, m22, b0, b1, b2, tol):
    """Solve the symmetric positive (semi)definite 3×3 system M x = b by the adjugate.

    ok is False when the Hadamard ratio det M / (m00 m11 m22) is <= tol: the columns
    of any factor C with M = C Cᵀ are then dependent to that relative tolerance (for the
    dual matrix of a state: its free moment columns do not span R³). Cheaper than a
    pivoted Cholesky and as accurate for these 3×3 systems once followed by a step of
    iterative refinement (which the QP kernel takes). Returns (ok, x0, x1, x2).
    """
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * c01 + m02 * c02
    dprod = m00 * m11 * m22
    if not (det > tol * dprod) or not (dprod > 0.0):
        return False, 0.0, 0.0, 0.0
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    inv = 1.0 / det
    return (True, (c00 * b0 + c01 * b1 + c02 * b2) * inv, (c01 * b0 + c11 * b1 + c12 * b2) * inv,
            (c02 * b0 + c12 * b1 + c22 * b2) * inv)


@jit
def inverse_small(n, W, brow, bcol, irow, icol, tol):
    """Inverse of the n×n block W[brow:brow+n, bcol:bcol+n] (n <= 3) by the adjugate.

    The inverse goes to W[irow:irow+n, icol:icol+n]. Returns False when |det| <= tol ×
    the product of the column norms (the Hadamard ratio: singular to that relative
    tolerance), or for n not in 1..3.
    """
    if n == 1:
        if not (abs(W[brow, bcol]) > 0.0):
            return False
        W[irow, icol] = 1.0 / W[brow, bcol]
        return True
    if n == 2:
        a, b = W[brow, bcol], W[brow, bcol + 1]
        c, d = W[brow + 1, bcol], W[brow + 1, bcol + 1]
        det = a * d - b * c
        if not (abs(det) > tol * math.hypot(a, c) * math.hypot(b, d)):
            return False
        W[irow, icol], W[irow, icol + 1] = d / det, -b / det
        W[irow + 1, icol], W[irow + 1, icol + 1] = -c / det, a / det
        return True
    if n != 3:
        return False
    a0, a1, a2 = W[brow, bcol], W[brow + 1, bcol], W[brow + 2, bcol]
    b0, b1, b2 = W[brow, bcol + 1], W[brow + 1, bcol + 1], W[brow + 2, bcol + 1]
    d0, d1, d2 = W[brow, bcol + 2], W[brow + 1, bcol + 2], W[brow + 2, bcol + 2]
    # rows of the inverse are cross products of the columns, over the determinant
    x0, x1, x2 = b1 * d2 - b2 * d1, b2 * d0 - b0 * d2, b0 * d1 - b1 * d0
    y0, y1, y2 = d1 * a2 - d2 * a1, d2 * a0 - d0 * a2, d0 * a1 - d1 * a0
    z0, z1, z2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    det = a0 * x0 + a1 * x1 + a2 * x2
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    nd = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if not (abs(det) > tol * na * nb * nd):
        return False
    W[irow, icol], W[irow, icol + 1], W[irow, icol + 2] = x0 / det, x1 / det, x2 / det
    W[irow + 1, icol], W[irow + 1, icol + 1], W[irow + 1, icol + 2] = y0 / det, y1 / det, y2 / det
    W[irow + 2, icol], W[irow + 2, icol + 1], W[irow + 2, icol + 2] = z0 / det, z1 / det, z2 / det
    return True


@jit
def lstsq_small(m, k, W, arow, brow, xrow, rrow, qrow, IW, prow, tol):
    """Least squares min ‖A x − b‖ with A = W[arow:arow+m, 0:k] (m <= 9, k <= 6), b = W[brow, 0:m].

    Householder QR with column pivoting (work rows: R at W[rrow:rrow+m], Qᵀb at
    W[qrow], the permutation at IW[prow]); x goes to W[xrow, 0:k]. Columns whose pivot is
    <= tol × the largest column norm are dependent: their x is 0 (a basic solution).
    Returns the numerical rank.
    """
    for i in range(m):
        W[qrow, i] = W[brow, i]
        for j in range(k):
            W[rrow + i, j] = W[arow + i, j]
    cn0 = 0.0
    for j in range(k):
        IW[prow, j] = j
        s = 0.0
        for i in range(m):
            s += W[rrow + i, j] * W[rrow + i, j]
        cn0 = max(cn0, math.sqrt(s))
    rank = 0
    for c in range(min(m, k)):
        best, bj = -1.0, c
        for j in range(c, k):
            s = 0.0
            for i in range(c, m):
                s += W[rrow + i, j] * W[rrow + i, j]
            if s > best:
                best, bj = s, j
        if not (math.sqrt(best) > tol * cn0):
            break
        if bj != c:
            for i in range(m):
                W[rrow + i, c], W[rrow + i, bj] = W[rrow + i, bj], W[rrow + i, c]
            IW[prow, c], IW[prow, bj] = IW[prow, bj], IW[prow, c]
        alpha = math.sqrt(best)
        if W[rrow + c, c] > 0:
            alpha = -alpha
        v0 = W[rrow + c, c] - alpha
        W[rrow + c, c] = v0
        vnorm2 = v0 * v0
        for i in range(c + 1, m):
            vnorm2 += W[rrow + i, c] * W[rrow + i, c]
        if vnorm2 > 0.0:
            for j in range(c + 1, k):
                s = 0.0
                for i in range(c, m):
                    s += W[rrow + i, c] * W[rrow + i, j]
                f = 2.0 * s / vnorm2
                for i in range(c, m):
                    W[rrow + i, j] -= f * W[rrow + i, c]
            s = 0.0
            for i in range(c, m):
                s += W[rrow + i, c] * W[qrow, i]
            f = 2.0 * s / vnorm2
            for i in range(c, m):
                W[qrow, i] -= f * W[rrow + i, c]
        W[rrow + c, c] = alpha
        rank += 1
    for j in range(k):
        W[xrow, j] = 0.0
    for c in range(rank - 1, -1, -1):
        s = W[qrow, c]
        for j in range(c + 1, rank):
            s -= W[rrow + c, j] * W[xrow, IW[prow, j]]
        W[xrow, IW[prow, c]] = s / W[rrow + c, c]
    return rank


@jit
def lu_solve(m, W, krow, rrow, srow, tol):
    """Solve K s = r, K = W[krow:krow+m, 0:m] (m <= 9), r = W[rrow, 0:m], into W[srow, 0:m].

    Gaussian elimination with partial pivoting, K and r overwritten. A pivot <= tol × the
    largest |entry| of K means singular: returns False.
    """
    cmax = 0.0
    for i in range(m):
        for j in range(m):
            cmax = max(cmax, abs(W[krow + i, j]))
    lim = tol * cmax
    for c in range(m):
        piv, best = c, abs(W[krow + c, c])
        for i in range(c + 1, m):
            if abs(W[krow + i, c]) > best:
                piv, best = i, abs(W[krow + i, c])
        if not (best > lim):
            return False
        if piv != c:
            for j in range(m):
                W[krow + c, j], W[krow + piv, j] = W[krow + piv, j], W[krow + c, j]
            W[rrow, c], W[rrow, piv] = W[rrow, piv], W[rrow, c]
        for i in range(c + 1, m):
            f = W[krow + i, c] / W[krow + c, c]
            if f != 0.0:
                for j in range(c + 1, m):
                    W[krow + i, j] -= f * W[krow + c, j]
                W[rrow, i] -= f * W[rrow, c]
    for c in range(m - 1, -1, -1):
        s = W[rrow, c]
        for j in range(c + 1, m):
            s -= W[krow + c, j] * W[srow, j]
        W[srow, c] = s / W[krow + c, c]
    return True


@jit
def range_basis(D, am, W, tol):
    """Rank r of the active columns of A (D rows D_A..) and an orthonormal basis in W rows W_Q..

    The first r columns of Q (3×3) span the active columns, compared as unit vectors
    (pivoted Gram–Schmidt): a column whose distance from the span of the chosen ones is
    <= tol is dependent. Zero columns are ignored.
    """
    n = D.shape[1]
    best, j1 = 0.0, -1
    for i in range(n):
        if (am >> i) & 1:
            s = D[D_A, i] ** 2 + D[D_A + 1, i] ** 2 + D[D_A + 2, i] ** 2
            if s > best:
                best, j1 = s, i
    for a in range(3):
        for c in range(3):
            W[W_Q + a, c] = 1.0 if a == c else 0.0
    if j1 < 0:
        return 0
    nrm = math.sqrt(best)
    q10, q11, q12 = D[D_A, j1] / nrm, D[D_A + 1, j1] / nrm, D[D_A + 2, j1] / nrm
    best2, v0, v1, v2 = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        if not (am >> i) & 1:
            continue
        s = math.sqrt(D[D_A, i] ** 2 + D[D_A + 1, i] ** 2 + D[D_A + 2, i] ** 2)
        if s == 0.0:
            continue
        u0, u1, u2 = D[D_A, i] / s, D[D_A + 1, i] / s, D[D_A + 2, i] / s
        d = u0 * q10 + u1 * q11 + u2 * q12
        w0, w1, w2 = u0 - d * q10, u1 - d * q11, u2 - d * q12
        wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if wn > best2:
            best2, v0, v1, v2 = wn, w0 / wn, w1 / wn, w2 / wn
    r = 1
    if best2 > tol:
        d = v0 * q10 + v1 * q11 + v2 * q12  # re-orthogonalise once for accuracy
        v0, v1, v2 = v0 - d * q10, v1 - d * q11, v2 - d * q12
        vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        q20, q21, q22 = v0 / vn, v1 / vn, v2 / vn
        r = 2
    else:  # any unit vector orthogonal to q1
        if abs(q10) <= abs(q11) and abs(q10) <= abs(q12):
            t0, t1, t2 = 0.0, -q12, q11
        elif abs(q11) <= abs(q12):
            t0, t1, t2 = q12, 0.0, -q10
        else:
            t0, t1, t2 = -q11, q10, 0.0
        tn = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        q20, q21, q22 = t0 / tn, t1 / tn, t2 / tn
    q30 = q11 * q22 - q12 * q21
    q31 = q12 * q20 - q10 * q22
    q32 = q10 * q21 - q11 * q20
    if r == 2:
        best3 = 0.0
        for i in range(n):
            if not (am >> i) & 1:
                continue
            s = math.sqrt(D[D_A, i] ** 2 + D[D_A + 1, i] ** 2 + D[D_A + 2, i] ** 2)
            if s > 0.0:
                best3 = max(best3, abs(D[D_A, i] * q30 + D[D_A + 1, i] * q31 + D[D_A + 2, i] * q32) / s)
        if best3 > tol:
            r = 3
    W[W_Q, 0], W[W_Q + 1, 0], W[W_Q + 2, 0] = q10, q11, q12
    W[W_Q, 1], W[W_Q + 1, 1], W[W_Q + 2, 1] = q20, q21, q22
    W[W_Q, 2], W[W_Q + 1, 2], W[W_Q + 2, 2] = q30, q31, q32
    return r


@jit
def working_rows(D, W, r):
    """W rows W_AT.. = QᵀA with rows >= r zeroed, W_BT = Qᵀb; for r = 3 a plain copy of A, b."""
    n = D.shape[1]
    for a in range(3):
        if r == 3:
            W[W_BT, a] = D[D_B, a]
            for i in range(n):
                W[W_AT + a, i] = D[D_A + a, i]
        else:
            W[W_BT, a] = W[W_Q, a] * D[D_B, 0] + W[W_Q + 1, a] * D[D_B, 1] + W[W_Q + 2, a] * D[D_B, 2]
            for i in range(n):
                if a < r:
                    W[W_AT + a, i] = (W[W_Q, a] * D[D_A, i] + W[W_Q + 1, a] * D[D_A + 1, i]
                                      + W[W_Q + 2, a] * D[D_A + 2, i])
                else:
                    W[W_AT + a, i] = 0.0
