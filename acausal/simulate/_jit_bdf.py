"""Machine-code kernel of the compiled BDF segments (`acausal.simulate.jit`), compiled by numba on first use and
cached on disk like `_jit_kernels`.

`bdf_segment` does what the event loop's Python segments do with `method="BDF"` (`acausal.simulate.bdf.BDF`
driven by `events.integrate(..., sample_guards=True)`), with the same formulas: the variable-order (1..5)
numerical differentiation formulas in backward-difference form with Shampine & Reichelt's step-size and order
selection, the simplified Newton iteration with its convergence-rate test, the Jacobian refreshed only when
Newton fails with an old one, the LU refactored only when h / alpha changes; the backward-difference dense
output; the guards at every step's end and at the inner samples, Brent's root and the report just past the
crossing (`_jit_kernels._scan`, shared with the RK45 kernel).

What differs from the Python path is the linear algebra: the Newton matrix ``I - c J`` is factorised dense
(partial pivoting, first largest pivot; the elimination follows the matrix's sparsity pattern, with the
dense loop's arithmetic, `_lu_sparse`) instead of by LAPACK band, SuperLU or dense LU, so the iterates agree
to round-off, not bit for bit. The Jacobian is the model's compiled one (called by address) where it is an
LLVM function of the work vector, else forward differences grouped by structurally orthogonal columns of its
pattern, with `bdf._FiniteDifferences`' increments.

Facts used (no code taken from other projects): the NDF coefficients and error constants (Shampine & Reichelt,
"The MATLAB ODE Suite", SIAM J. Sci. Comput. 18 (1997), table 1 and eq. 2.3), the change of step size by
R(rho) U (ibid., section 2.2), the Newton convergence test (Hairer & Wanner, Solving ODEs II, section IV.8);
see `acausal.simulate.bdf`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jit_kernels import (BDF, EVENT, FULL, GRID, REACHED, TOO_SMALL, UNSOLVED, _guard_values, _interp, _scan,
                           call_llvm, evaluate, make_toggle, record_toggle, toggle_kind)
from .bdf import _ALPHA, _ERROR_CONST, _GAMMA, MAX_FACTOR, MAX_ORDER, MIN_FACTOR, NEWTON_MAXITER
from .segment import STALL_STEPS


@njit(cache=True)
def _trailing_zeros_loop(b):
    """The number of trailing zero bits of a nonzero uint64, by a loop: where a numba version no longer has
    the intrinsic below (it is in numba's internals)."""
    k = 0
    while (b & 1) == 0:
        b >>= 1
        k += 1
    return k


try:
    from numba.cpython.unsafe.numbers import trailing_zeros
except ImportError:
    trailing_zeros = _trailing_zeros_loop


EPS = float(np.finfo(float).eps)
ALPHA = np.asarray(_ALPHA, dtype=float)
ERROR_CONST = np.asarray(_ERROR_CONST, dtype=float)
GAMMA = np.asarray(_GAMMA, dtype=float)

# slots of the kernel's persistent scalars S (kept between calls when the output buffer was full)
S_H, S_ORDER, S_EQUAL, S_STALE, S_CURRENT, S_FRESH = 0, 1, 2, 3, 4, 5
# counters C: right-hand sides, Jacobians, LU factorisations, steps
C_FEV, C_JEV, C_LU, C_STEPS = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def _rescale(D, order, rho, RU, R, U, T):
    """D[:order + 1] <- (R(rho) U)^T D[:order + 1] (bdf._rescale_differences); T: (MAX_ORDER + 1, n) work."""
    if rho == 1.0:
        return
    k = order + 1
    for j in range(k):
        R[0, j] = 1.0
        U[0, j] = 1.0
    for i in range(1, k):
        for j in range(k):
            R[i, j] = R[i - 1, j] * (i - 1 - rho * j) / i
            U[i, j] = U[i - 1, j] * (i - 1 - j) / i
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for m in range(k):
                acc += R[i, m] * U[m, j]
            RU[i, j] = acc
    n = D.shape[1]
    for j in range(k):
        for c in range(n):
            acc = 0.0
            for i in range(k):
                acc += RU[i, j] * D[i, c]
            T[j, c] = acc
    for j in range(k):
        for c in range(n):
            D[j, c] = T[j, c]


@njit(cache=True, error_model="numpy")
def _lu(M, piv, nz, cnt):
    """In-place LU with partial pivoting (first largest pivot) of the dense M; False when a pivot is exactly
    zero. The nonzero columns of each row of L and U are listed in nz[r, :cnt[r, 0]] (L) and
    nz[r, cnt[r, 0]:cnt[r, 0] + cnt[r, 1]] (U, without the diagonal) for the solves. See `_lu_sparse`."""
    n = M.shape[0]
    P = np.zeros((2 * n + 2, (n + 63) >> 6), dtype=np.uint64)
    for i in range(n):
        for w in range(P.shape[1]):
            b = 0
            j0 = w << 6
            for j in range(j0, min(n, j0 + 64)):
                b |= np.int64(M[i, j] != 0.0) << (j - j0)
            P[i, w] = np.uint64(b)
    return _lu_sparse(M, piv, nz, cnt, P)


@njit(cache=True, error_model="numpy")
def _lu_sparse(M, piv, nz, cnt, P):
    """`_lu` of the n x n M with the work array P (2 n + 2, (n + 63) // 64), zeros but for P[:n], the bits of
    the columns of each row that may be nonzero (column j of row i is bit j & 63 of P[i, j >> 6]; a superset
    of M's nonzeros will do).

    The Newton matrices of drivelines are sparse, and the plain dense loop spends its time on exact zeros.
    This one keeps the pattern as bitsets of the rows (R = P[:n]) and of the columns (K = P[n:2 n], the
    transpose of R on the columns not yet eliminated), updated on fill-in and on row swaps: the pivot search
    and the elimination visit only the rows of the pivot column that may be nonzero (in increasing row
    order), a row swap and a row update only the rows' nonzero columns, and the lists nz only the pattern.
    The arithmetic is the dense loop's, so that piv, the L and U nonzeros, the diagonal, nz and cnt and the
    result are bit for bit those of the dense factorisation: the same pivots (best starts at |M[c, c]| and
    is replaced only by a strictly larger one, NaN never), each entry M[r, j] receives its updates
    M[r, j] -= f M[c, j] in increasing pivot column c, and every update skipped is one the dense loop skips
    too (f = M[r, c] * (1 / M[c, c]) an exact zero). Where 1 / M[c, c] is not finite (a subnormal or NaN
    pivot) 0 * (1 / M[c, c]) is NaN, not zero, and column c is eliminated by the dense loop over all the
    rows below. What may differ from the dense loop is the sign of zeros that are never read: of those of L
    that the dense loop writes as 0 * (1 / M[c, c]) and this one leaves as they were, and of the zeros
    outside the pattern that a row swap leaves in place; `_lu_solve` reads only the listed entries and the
    diagonal."""
    n = M.shape[0]
    nw = P.shape[1]
    one = np.uint64(1)
    zero = np.uint64(0)
    R = P[:n]
    K = P[n:2 * n]
    cm = P[2 * n]                                           # the pivot row's nonzero columns after c,
    rm = P[2 * n + 1]                                       # the rows updated
    for i in range(n):
        bi = one << np.uint64(i & 63)
        wi = i >> 6
        for w in range(nw):
            b = R[i, w]
            while b != zero:
                K[(w << 6) + np.int64(trailing_zeros(b)), wi] |= bi
                b &= b - one
    ix = np.empty(2 * n, dtype=np.int64)
    cols = ix[:n]
    rows = ix[n:]
    for c in range(n):
        w0 = (c + 1) >> 6                                   # the rows / columns after c: words w0.. of K, R,
        m0 = ~((one << np.uint64((c + 1) & 63)) - one)      # the first one masked by m0
        p = c
        best = abs(M[c, c])
        nr = 0
        for w in range(w0, nw):
            b = K[c, w] & m0 if w == w0 else K[c, w]
            while b != zero:
                r = (w << 6) + np.int64(trailing_zeros(b))
                b &= b - one
                rows[nr] = r
                nr += 1
                a = abs(M[r, c])
                gt = a > best
                best = a if gt else best
                p = r if gt else p
        piv[c] = p
        if M[p, c] == 0.0:
            return False
        if p != c:                                          # swap rows c and p: M and R, and K on j >= c
            wc, bc = c >> 6, one << np.uint64(c & 63)       # (outside the pattern both rows are zeros)
            wp, bp = p >> 6, one << np.uint64(p & 63)
            for w in range(nw):
                b = R[c, w] | R[p, w]
                tmp_b = R[c, w]
                R[c, w] = R[p, w]
                R[p, w] = tmp_b
                while b != zero:
                    j = (w << 6) + np.int64(trailing_zeros(b))
                    b &= b - one
                    tmp = M[c, j]
                    M[c, j] = M[p, j]
                    M[p, j] = tmp
                    if j >= c and ((K[j, wc] & bc) != zero) != ((K[j, wp] & bp) != zero):
                        K[j, wc] ^= bc
                        K[j, wp] ^= bp
            # rows (those of column c below c before the swap) holds p, now the old row c: its M[p, c] is
            # the old M[c, c], the only entry of column c that moved below c
        # row c is final now: its L part (the columns before c) into nz[c], then its U part (the pivot row's
        # nonzero columns, which the elimination of column c uses)
        kl = 0
        for w in range((c >> 6) + 1):
            b = R[c, w]
            if w == c >> 6:
                b &= (one << np.uint64(c & 63)) - one
            while b != zero:
                j = (w << 6) + np.int64(trailing_zeros(b))
                b &= b - one
                if M[c, j] != 0.0:
                    nz[c, kl] = j
                    kl += 1
        k = 0
        for w in range(nw):
            cm[w] = zero
            rm[w] = zero
        for w in range(w0, nw):
            b = R[c, w] & m0 if w == w0 else R[c, w]
            while b != zero:
                t = np.int64(trailing_zeros(b))
                j = (w << 6) + t
                b &= b - one
                if M[c, j] != 0.0:
                    cols[k] = j
                    nz[c, kl + k] = j
                    k += 1
                    cm[w] |= one << np.uint64(t)
        cnt[c, 0] = kl
        cnt[c, 1] = k
        inv = 1.0 / M[c, c]
        nu = 0
        if abs(inv) < np.inf:
            for s in range(nr):
                r = rows[s]
                f = M[r, c] * inv
                M[r, c] = f
                if f != 0.0:
                    for q in range(k):
                        j = cols[q]
                        M[r, j] -= f * M[c, j]
                    rm[r >> 6] |= one << np.uint64(r & 63)
                    rows[nu] = r                            # (s >= nu: rows[s] is read already)
                    nu += 1
        else:                                               # 0 * inv is NaN: the dense loop
            wc, bc = c >> 6, one << np.uint64(c & 63)
            for r in range(c + 1, n):
                f = M[r, c] * inv
                M[r, c] = f
                if f != 0.0:
                    for q in range(k):
                        j = cols[q]
                        M[r, j] -= f * M[c, j]
                    rm[r >> 6] |= one << np.uint64(r & 63)
                    R[r, wc] |= bc
                    rows[nu] = r
                    nu += 1
        for w in range(w0, nw):                             # the fill-in into the bits of rows and columns
            b = cm[w]
            if b != zero:
                for s in range(nu):
                    R[rows[s], w] |= b
            b = rm[w]
            if b != zero:
                for q in range(k):
                    K[cols[q], w] |= b
    return True


@njit(cache=True, error_model="numpy")
def _lu_solve(M, piv, nz, cnt, b):
    n = b.size
    for c in range(n):
        p = piv[c]
        if p != c:
            tmp = b[c]
            b[c] = b[p]
            b[p] = tmp
    for r in range(n):
        acc = b[r]
        for q in range(cnt[r, 0]):
            j = nz[r, q]
            acc -= M[r, j] * b[j]
        b[r] = acc
    for r in range(n - 1, -1, -1):
        acc = b[r]
        k0 = cnt[r, 0]
        for q in range(k0, k0 + cnt[r, 1]):
            j = nz[r, q]
            acc -= M[r, j] * b[j]
        b[r] = acc / M[r, r]


@njit(cache=True, error_model="numpy")
def _stage_jacobian(v, sj, J):
    """d x'/d x of a model with torn loops by the implicit function theorem, from the partial derivatives v
    (`acausal.compiler.jacobian.StageJacobian`: the same chain on small dense matrices) into the dense J.
    sj packs the StageJacobian's index arrays (`jit._pack_stage_jacobian`). A singular block gives NaN rows,
    as there."""
    n = J.shape[0]
    nb, nz = sj[0], sj[1]
    Zx = np.zeros((nz, n))
    for b in range(nb):
        h = 4 + 8 * b
        zr, m, gz, ngz, gx, ngx, gzz, ngzz = sj[h], sj[h + 1], sj[h + 2], sj[h + 3], sj[h + 4], sj[h + 5], \
            sj[h + 6], sj[h + 7]
        G = np.zeros((m, m))
        for e in range(ngz):
            q = sj[gz + e]
            G[q // m, q % m] = v[sj[gz + ngz + e]]
        X = np.zeros((m, n))
        for e in range(ngx):
            q = sj[gx + e]
            X[q // n, q % n] = v[sj[gx + ngx + e]]
        if ngzz:
            Gzz = np.zeros((m, nz))
            for e in range(ngzz):
                q = sj[gzz + e]
                Gzz[q // nz, q % nz] = v[sj[gzz + ngzz + e]]
            for i in range(m):
                for k in range(nz):
                    g = Gzz[i, k]
                    if g != 0.0:
                        for j in range(n):
                            X[i, j] += g * Zx[k, j]
        # G Z = X by `_lu` (partial pivoting), Zx[zr] = -Z
        piv = np.empty(m, dtype=np.int64)
        nzm = np.empty((m, m), dtype=np.int64)
        cntm = np.empty((m, 2), dtype=np.int64)
        singular = not _lu(G, piv, nzm, cntm)
        col = np.empty(m)
        for j in range(n):
            for i in range(m):
                col[i] = X[i, j]
            if not singular:
                _lu_solve(G, piv, nzm, cntm, col)
            for i in range(m):
                Zx[sj[zr + i], j] = np.nan if singular else -col[i]
    J[:] = 0.0
    fx, nfx, fz, nfz = sj[2], sj[3], sj[4 + 8 * nb], sj[5 + 8 * nb]
    for e in range(nfx):
        q = sj[fx + e]
        J[q // n, q % n] = v[sj[fx + nfx + e]]
    for e in range(nfz):
        q = sj[fz + e]
        i, k = q // nz, q % nz
        g = v[sj[fz + nfz + e]]
        if g != 0.0:
            for j in range(n):
                J[i, j] += g * Zx[k, j]


@njit(cache=True, error_model="numpy")
def _jacobian(t, y, J, jac, sj, jrows, jcols, jgroup, n_groups, thresh, W, fin, st, st_k, st_off, st_slots, buf,
              out, vals, C):
    """The dense Jacobian at (t, y) into J, after the stages have put the loops' unknowns into W: the compiled
    values on the pattern (jac = (address, user data, 0)), or the compiled partial derivatives of a model with
    torn loops chained by `_stage_jacobian` (jac = (address, user data, number of partials), sj its indices),
    or grouped forward differences where there is no compiled Jacobian or its values are not finite. False
    where a stage's matrix is singular."""
    n = y.size
    C[C_JEV] += 1
    if not evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
        return False                 # (the loops' unknowns into W; not counted, as in RhsEvaluator.jac_values)
    finite = False
    if jac[0] != 0 and jac[2] == 0:
        call_llvm(jac[0], vals, W, jac[1])
        finite = True
        for e in range(vals.size):
            if not (abs(vals[e]) < np.inf):
                finite = False
                break
        if finite:
            J[:] = 0.0
            for e in range(jrows.size):
                J[jrows[e], jcols[e]] += vals[e]         # repeated entries are summed (bdf._DenseNewton)
            return True
    elif jac[0] != 0:
        parts = np.empty(jac[2])
        call_llvm(jac[0], parts, W, jac[1])
        _stage_jacobian(parts, sj, J)
        finite = True
        for i in range(n):
            for j in range(n):
                if not (abs(J[i, j]) < np.inf):
                    finite = False
        if finite:
            return True
    J[:] = 0.0
    f0 = out[:n].copy()
    delta = np.empty(n)
    for i in range(n):
        d = math.sqrt(EPS) * max(abs(y[i]), thresh[i])
        if y[i] < 0:
            d = -d
        delta[i] = (y[i] + d) - y[i]
    yp = np.empty(n)
    for g in range(n_groups):
        for i in range(n):
            yp[i] = y[i] + delta[i] if jgroup[i] == g else y[i]
        if not evaluate(t, yp, W, fin, st, st_k, st_off, st_slots, buf, out):
            return False
        C[C_FEV] += 1
        for e in range(jrows.size):
            c = jcols[e]
            if jgroup[c] == g:
                J[jrows[e], c] = (out[jrows[e]] - f0[jrows[e]]) / delta[c]
    return True


@njit(cache=True, error_model="numpy")
def _factor(J, c, M, piv, nz, cnt, C):
    """M = I - c J and its LU (`_lu`), M's pattern taken while filling it."""
    n = J.shape[0]
    P = np.zeros((2 * n + 2, (n + 63) >> 6), dtype=np.uint64)
    for i in range(n):
        for w in range(P.shape[1]):
            b = 0
            j0 = w << 6
            for j in range(j0, min(n, j0 + 64)):
                v = -c * J[i, j]
                M[i, j] = v
                b |= np.int64(v != 0.0) << (j - j0)
            P[i, w] = np.uint64(b)
        M[i, i] += 1.0
        P[i, i >> 6] |= np.uint64(1) << np.uint64(i & 63)
    C[C_LU] += 1
    return _lu_sparse(M, piv, nz, cnt, P)


@njit(cache=True, error_model="numpy")
def _wrms(v, inv_scale):
    n = v.size
    acc = 0.0
    for i in range(n):
        x = v[i] * inv_scale[i]
        acc += x * x
    return math.sqrt(acc / n) if n else 0.0


@njit(cache=True, error_model="numpy")
def bdf_segment(W, fin, st, st_k, st_off, st_slots, y0, t0, t_bound, rtol, atol, max_step,
                jac, sj, jrows, jcols, jgroup, n_groups, S, D, J, M, piv, nz, cnt, C,
                gk, gv0, gz, gdir, g_old, teval, teval_i, T_out, Y_out, n_out, y_end, t_hit, steps0):
    """Integrate from (t0, y0) towards t_bound with BDF until the first guard crossing.

    Persistent state (allocated by the caller, kept between calls when the output buffer was full, or with
    `teval` after STALL_STEPS steps, when it returns FULL): S (step
    size, order, equal steps, LU stale, Jacobian current, fresh start flag), D (MAX_ORDER + 3, n) backward
    differences, J the dense Jacobian, M, piv, nz and cnt its Newton matrix's LU (`_lu`), g_old the guards at the last step's
    end, C the counters (rhs calls, Jacobians, LUs, steps). Outputs as `_jit_kernels.segment`. Returns
    (status, n_out, t reached, guard index that fired or -1, teval_i)."""
    n = y0.size
    m = gk.size
    out = np.empty(fin[2])
    buf = np.empty(max(fin[3], 1))
    vals = np.empty(jrows.size)
    yb = np.empty(n)
    R = np.empty((MAX_ORDER + 1, MAX_ORDER + 1))
    U = np.empty((MAX_ORDER + 1, MAX_ORDER + 1))
    RU = np.empty((MAX_ORDER + 1, MAX_ORDER + 1))
    T = np.empty((MAX_ORDER + 1, n))
    rtol = max(rtol, 100 * EPS)
    newton_tol = max(10 * EPS / rtol, min(0.03, rtol ** 0.5))
    thresh = np.empty(n)
    for i in range(n):
        thresh[i] = max(atol[i] / max(rtol, EPS), 1e-10)
    t = t0
    fired = -1
    if S[S_FRESH] != 0.0:
        # the start: derivative, guards, initial step (order 1), the first Jacobian
        if not evaluate(t, y0, W, fin, st, st_k, st_off, st_slots, buf, out):
            return UNSOLVED, n_out, t, -1, teval_i
        C[C_FEV] += 1
        f0 = out[:n].copy()
        _guard_values(out, gk, gv0, gz, g_old)
        span = abs(t_bound - t)
        if n == 0 or span == 0.0:
            h_abs = span
        else:
            acc0 = 0.0
            acc1 = 0.0
            scale = np.empty(n)
            for i in range(n):
                scale[i] = atol[i] + abs(y0[i]) * rtol
                acc0 += (y0[i] / scale[i]) ** 2
                acc1 += (f0[i] / scale[i]) ** 2
            d0 = math.sqrt(acc0 / n)
            d1 = math.sqrt(acc1 / n)
            h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
            h0 = min(h0, span)
            if not evaluate(t + h0, y0 + h0 * f0, W, fin, st, st_k, st_off, st_slots, buf, out):
                return UNSOLVED, n_out, t, -1, teval_i
            C[C_FEV] += 1
            acc2 = 0.0
            for i in range(n):
                acc2 += ((out[i] - f0[i]) / scale[i]) ** 2
            d2 = math.sqrt(acc2 / n) / h0
            if d1 <= 1e-15 and d2 <= 1e-15:
                h1 = max(1e-6, h0 * 1e-3)
            else:
                h1 = (0.01 / max(d1, d2)) ** 0.5
            h_abs = min(min(100 * h0, h1), min(span, max_step))
            if not (abs(h_abs) < np.inf):
                return UNSOLVED, n_out, t, -1, teval_i      # the Python path raises the error
        D[:] = 0.0
        D[0] = y0
        D[1] = f0 * h_abs
        S[S_H] = h_abs
        S[S_ORDER] = 1.0
        S[S_EQUAL] = 0.0
        S[S_STALE] = 1.0
        if n and not _jacobian(t, y0, J, jac, sj, jrows, jcols, jgroup, n_groups, thresh, W, fin, st, st_k, st_off,
                               st_slots, buf, out, vals, C):
            return UNSOLVED, n_out, t, -1, teval_i
        S[S_CURRENT] = 1.0
        S[S_FRESH] = 0.0
        if teval.size == 0:
            T_out[n_out] = t
            Y_out[n_out] = y0
            n_out += 1
    y = D[0].copy()
    h_abs = S[S_H]
    order = int(S[S_ORDER])
    n_equal = int(S[S_EQUAL])
    stale = S[S_STALE] != 0.0
    current = S[S_CURRENT] != 0.0
    gm = np.empty((GRID + 1, m))
    tg = np.empty(GRID + 1)
    have = np.zeros(GRID + 1, dtype=np.bool_)
    stack = np.empty((2 * GRID + 2, 3), dtype=np.int64)
    g_new = np.empty(m)
    y_pred = np.empty(n)
    psi = np.empty(n)
    inv_scale = np.empty(n)
    yn = np.empty(n)
    d = np.empty(n)
    w = np.empty(n)
    dy = np.empty(n)
    status = 99
    if t == t_bound:
        status = REACHED
    cap = T_out.size
    use_teval = teval.size > 0
    steps_here = 0
    while status == 99:
        if (not use_teval and n_out >= cap) or (steps_here > 0 and (steps0 + steps_here) % STALL_STEPS == 0):
            # the rows are full, or the segment's steps (steps0 before this call) reached a multiple of
            # STALL_STEPS: the caller checks that it is not stalled, as the Python segments check
            status = FULL
            break
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            if h_abs > max_step * (1.0 + 16 * EPS):
                _rescale(D, order, max_step / h_abs, RU, R, U, T)
                n_equal = 0
            h_abs = max_step
        elif h_abs < min_step:
            _rescale(D, order, min_step / h_abs, RU, R, U, T)
            h_abs = min_step
            n_equal = 0
        n_iter = 0
        err = 0.0
        while True:
            if not h_abs >= min_step:
                status = TOO_SMALL
                break
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0:
                t_new = t_bound
                _rescale(D, order, abs(t_new - t) / h_abs, RU, R, U, T)
                n_equal = 0
                stale = True
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                acc = 0.0
                for j in range(order + 1):
                    acc += D[j, i]
                y_pred[i] = acc
                inv_scale[i] = 1.0 / (atol[i] + rtol * abs(acc))
                acc = 0.0
                for j in range(1, order + 1):
                    acc += GAMMA[j] / ALPHA[order] * D[j, i]
                psi[i] = acc
            c = h / ALPHA[order]
            ok = False
            while True:
                if stale:
                    stale = False
                    if not _factor(J, c, M, piv, nz, cnt, C):
                        ok = False
                        n_iter = 1
                        factored = False
                    else:
                        factored = True
                else:
                    factored = True
                if factored:
                    # simplified Newton for d = y - y_pred: (I - c J) dy = c f(y) - psi - d
                    yn[:] = y_pred
                    d[:] = 0.0
                    w[:] = psi
                    norm_old = -1.0
                    rate = 0.0
                    ok = False
                    n_iter = NEWTON_MAXITER
                    for k in range(NEWTON_MAXITER):
                        if not evaluate(t_new, yn, W, fin, st, st_k, st_off, st_slots, buf, out):
                            return UNSOLVED, n_out, t, -1, teval_i
                        C[C_FEV] += 1
                        for i in range(n):
                            dy[i] = c * out[i] - w[i]
                        _lu_solve(M, piv, nz, cnt, dy)
                        norm = _wrms(dy, inv_scale)
                        if not norm < np.inf:
                            n_iter = k + 1
                            break
                        if norm_old >= 0.0:
                            rate = norm / norm_old
                            if rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * norm > newton_tol:
                                n_iter = k + 1
                                if norm <= 100 * EPS * _wrms(yn, inv_scale):
                                    ok = True
                                break
                        for i in range(n):
                            yn[i] += dy[i]
                            d[i] += dy[i]
                            w[i] += dy[i]
                        if norm == 0.0 or (norm_old >= 0.0 and rate / (1.0 - rate) * norm < newton_tol):
                            ok = True
                            n_iter = k + 1
                            break
                        norm_old = norm
                if ok or current:
                    break
                if not _jacobian(t_new, y_pred, J, jac, sj, jrows, jcols, jgroup, n_groups, thresh, W, fin, st, st_k,
                                 st_off, st_slots, buf, out, vals, C):
                    return UNSOLVED, n_out, t, -1, teval_i
                stale = True
                current = True
            if not ok:
                h_abs *= 0.5
                _rescale(D, order, 0.5, RU, R, U, T)
                n_equal = 0
                stale = True
                continue
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            for i in range(n):
                inv_scale[i] = 1.0 / (atol[i] + rtol * abs(yn[i]))
            err = ERROR_CONST[order] * _wrms(d, inv_scale)
            if not err <= 1.0:
                rho = max(MIN_FACTOR, safety * err ** (-1.0 / (order + 1))) if err > 1.0 else 0.5
                h_abs *= rho
                _rescale(D, order, rho, RU, R, U, T)
                n_equal = 0
                continue
            break
        if status == TOO_SMALL:
            break
        # accepted
        C[C_STEPS] += 1
        steps_here += 1
        t_old = t
        n_equal += 1
        t = t_new
        current = False
        for i in range(n):
            D[order + 2, i] = d[i] - D[order + 1, i]
            D[order + 1, i] = d[i]
        for j in range(order, -1, -1):
            for i in range(n):
                D[j, i] += D[j + 1, i]
        if n_equal >= order + 1:
            # order and step-size selection
            err_m = np.inf
            if order > 1:
                err_m = ERROR_CONST[order - 1] * _wrms(D[order], inv_scale)
            err_p = np.inf
            if order < MAX_ORDER:
                err_p = ERROR_CONST[order + 1] * _wrms(D[order + 2], inv_scale)
            f_m = err_m ** (-1.0 / order) if err_m > 0 else np.inf
            f_0 = err ** (-1.0 / (order + 1)) if err > 0 else np.inf
            f_p = err_p ** (-1.0 / (order + 2)) if err_p > 0 else np.inf
            best = 0
            fb = f_m
            if f_0 > fb:
                best = 1
                fb = f_0
            if f_p > fb:
                best = 2
                fb = f_p
            order += best - 1
            rho = min(min(MAX_FACTOR, safety * fb), max_step / h_abs)
            if abs(rho - 1.0) <= 16 * EPS:
                rho = 1.0
            h_abs = h_abs * rho
            _rescale(D, order, rho, RU, R, U, T)
            n_equal = 0
            if rho != 1.0 or best != 1:
                stale = True
        y[:] = yn
        if t == t_bound:
            status = REACHED
        t_stop = t
        Q = D[:order + 1]           # the step's interpolant (D changes only in the next step)
        if m:
            # the guards at the step's end, then inside it
            if not evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
                return UNSOLVED, n_out, t_old, -1, teval_i
            C[C_FEV] += 1
            _guard_values(out, gk, gv0, gz, g_new)
            fired_k, t_stop = _scan(BDF, Q, t_old, h_abs, yb, t, g_old, g_new, gm, tg, have, stack, yb, W, fin,
                                    st, st_k, st_off, st_slots, buf, out, gk, gv0, gz, gdir, t_hit)
            if fired_k == -2:
                return UNSOLVED, n_out, t_old, -1, teval_i
            if fired_k >= 0:
                fired = fired_k
                _interp(BDF, Q, t, h_abs, yb, t_stop, y_end)
                y = y_end.copy()
                status = EVENT
            g_old[:] = g_new
        if not use_teval:
            T_out[n_out] = t_stop
            Y_out[n_out] = y
            n_out += 1
        else:
            while teval_i < teval.size and teval[teval_i] <= t_stop:
                if teval[teval_i] == t_stop:
                    yb[:] = y            # the step's state (as the Python path gives it)
                else:
                    _interp(BDF, Q, t, h_abs, yb, teval[teval_i], yb)
                T_out[n_out] = teval[teval_i]
                Y_out[n_out] = yb
                n_out += 1
                teval_i += 1
        if status == EVENT:
            t = t_stop
            t_hit[0] = t_stop
    S[S_H] = h_abs
    S[S_ORDER] = order
    S[S_EQUAL] = n_equal
    S[S_STALE] = 1.0 if stale else 0.0
    S[S_CURRENT] = 1.0 if current else 0.0
    y_end[:] = y
    return status, n_out, t, fired, teval_i



@njit(cache=True, error_model="numpy")
def bdf_segment_toggling(W, fin, st, st_k, st_off, st_slots, y0, t0, bounds, rtol, atol, max_step,
                         jac, sj, jrows, jcols, jgroup, n_groups, S, D, J, M, piv, nz, cnt, C,
                         gk, gv0, gz, gdir, g_old, teval, teval_i, T_out, Y_out, n_out, y_end, t_hit,
                         rel_first, rel_w, grp_lo, grp_hi, tog_row, tog_rel, tog_t, tog_y, tog_full, tog_nfev,
                         tog_samples, tog_guards, tog_mid, tog_counts, state):
    """`bdf_segment`, continued past relation crossings and time stops as `_jit_kernels.segment_toggling`
    continues the RK45 segment: after each toggle the integration starts again from its point as a new BDF
    segment would (S's fresh-start flag: a new first step of order 1, a new Jacobian). The records are those
    of `segment_toggling`, with tog_nfev, tog_counts from C (right-hand sides, Jacobians, factorisations
    since the segment's start; the toggle's own evaluation is the event iteration's and not counted).

    state[0]: toggles made so far, state[3]: the bound the call runs to (an index into bounds), state[4]: the
    steps of the current part (since the last toggle: `bdf_segment`'s stall check counts them, and the
    caller's on FULL); state[1] and state[2] are not used (C counts across calls, and a fresh start writes
    its own first row). A fresh start
    that finds the output full returns FULL with the toggle's point in y_end: the caller calls again from it.
    Returns what `bdf_segment` returns."""
    n_full = fin[2]
    out = np.empty(n_full)
    buf = np.empty(max(fin[3], 1))
    y = y0.copy()
    t = t0
    while True:
        if S[S_FRESH] != 0.0 and n_out >= T_out.size:
            y_end[:] = y
            return FULL, n_out, t, -1, teval_i
        b = state[3]
        t_bound = bounds[b]
        steps_before = C[C_STEPS]
        status, n_out, t, fired, teval_i = bdf_segment(W, fin, st, st_k, st_off, st_slots, y, t, t_bound, rtol, atol,
                                                       max_step, jac, sj, jrows, jcols, jgroup, n_groups, S, D, J,
                                                       M, piv, nz, cnt, C, gk, gv0, gz, gdir, g_old, teval, teval_i,
                                                       T_out, Y_out, n_out, y_end, t_hit, state[4])
        state[4] += C[C_STEPS] - steps_before
        k = state[0]
        if k >= tog_row.size:
            return status, n_out, t, fired, teval_i
        r, t_at, mid, guarded = toggle_kind(status, fired, rel_first, t_hit, t_bound, bounds, b)
        if r == -2:
            return status, n_out, t, fired, teval_i
        if not make_toggle(r, t_at, y_end, mid, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz, gdir,
                           rel_first, rel_w, grp_lo, grp_hi, guarded):
            return status, n_out, t, fired, teval_i
        record_toggle(k, r, t_at, y_end, out, mid, n_out, C[C_FEV], t_hit[1], C[C_JEV], C[C_LU], gv0, gz, gdir,
                      tog_row, tog_rel, tog_t, tog_y, tog_full, tog_nfev, tog_samples, tog_guards, tog_mid,
                      tog_counts)
        state[0] = k + 1
        if r < 0:
            state[3] = b + 1
        state[4] = 0
        t = t_at
        y = y_end.copy()
        S[S_FRESH] = 1.0


from . import _jit_kernels as _kernels_mod, bdf as _bdf_mod, crossings as _crossings, segment as _segment_mod  # noqa: E402

_kernels_mod.depend_on_sources(globals(), _kernels_mod, _bdf_mod, _crossings, _segment_mod)
