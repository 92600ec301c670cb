"""Machine-code kernels of the compiled RK45 segments (`acausal.simulate.jit`), compiled by numba on first use
and cached on disk (numba's `cache=True`: in this package's __pycache__, or numba's user cache directory when
that is not writable).

The kernels do what `acausal.simulate.segment.solve_segment(..., sample_guards=True)` and
`acausal.simulate.crossings.first_crossing` do in Python, step for step with the same formulas: the
Dormand-Prince 5(4) step and scipy's step-size control, scipy's initial step, the quartic dense output, the
guards' values at every step end and at the inner samples (the midpoint, recursively halved where a guard
bends towards 0), Brent's method on the dense output (the algorithm of scipy's brentq.c: R. P. Brent,
"Algorithms for Minimization without Derivatives", 1973, ch. 4) and the report just past the crossing.

The model's functions are the LLVM functions symengine compiled for it (`Lambdify(backend="llvm")`); a
kernel calls them through their addresses (`call_llvm`), so nothing is compiled per model: the kernels are
compiled once per installation. Division follows IEEE arithmetic (error_model="numpy": x / 0 is inf or
NaN, as in the C of scipy's brentq and in numpy), never a Python exception.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .crossings import REFINE_DEPTH
# the Dormand-Prince tableau, dense-output matrix and step-control constants of the Python segments
from .segment import _EXPONENT as EXPONENT, A, B, C, E, MAX_FACTOR, MIN_FACTOR, P, SAFETY, STALL_STEPS

EPS = float(np.finfo(float).eps)
GRID = 1 << REFINE_DEPTH          # inner samples lie on the dyadic points of the step, at most GRID - 1 of them
C = np.asarray(C, dtype=float)    # numba freezes these module-level arrays into the kernels as constants
A, B, E, P = (np.asarray(M, dtype=float) for M in (A, B, E, P))

# kernel status codes
REACHED, EVENT, TOO_SMALL, FULL, UNSOLVED = 0, 1, -1, 2, 3
# dense-output kinds
RK, BDF = 0, 1


@intrinsic
def call_llvm(typingctx, fptr, out, inp, user):
    """Call a symengine LLVM function `void f(double *out, const double *in, void *user_data)` by address."""
    sig = types.void(fptr, out, inp, user)

    def codegen(context, builder, signature, args):
        dbl = ir.DoubleType().as_pointer()
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [dbl, dbl, i8p])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        o = context.make_array(signature.args[1])(context, builder, args[1]).data
        i = context.make_array(signature.args[2])(context, builder, args[2]).data
        builder.call(fn, [o, i, builder.inttoptr(args[3], i8p)])
        return context.get_dummy_value()
    return sig, codegen


@njit(cache=True, error_model="numpy")
def _solve(v, k):
    """Solve A z = b in place, A = v[:k*k] row-major, b = v[k*k:k*k+k] (the solution replaces b): the
    arithmetic of `acausal.compiler.stages._small_solve` (partial pivoting, first largest pivot). False when
    a pivot is exactly zero."""
    kk = k * k
    if k == 1:
        if v[0] == 0.0:
            return False
        v[1] = v[1] / v[0]
        return True
    if k == 2:
        a, b_, c, d, e, f = v[0], v[1], v[2], v[3], v[4], v[5]
        if abs(c) > abs(a):
            a, b_, c, d, e, f = c, d, a, b_, f, e
        if a == 0.0:
            return False
        m = c / a
        d2 = d - m * b_
        if d2 == 0.0:
            return False
        z1 = (f - m * e) / d2
        v[4] = (e - b_ * z1) / a
        v[5] = z1
        return True
    for c in range(k):
        p = c
        best = abs(v[c * k + c])
        for r in range(c + 1, k):
            if abs(v[r * k + c]) > best:
                best = abs(v[r * k + c])
                p = r
        if v[p * k + c] == 0.0:
            return False
        if p != c:
            for j in range(k):
                tmp = v[c * k + j]
                v[c * k + j] = v[p * k + j]
                v[p * k + j] = tmp
            tmp = v[kk + c]
            v[kk + c] = v[kk + p]
            v[kk + p] = tmp
        piv = v[c * k + c]
        for r in range(c + 1, k):
            f = v[r * k + c] / piv
            if f != 0.0:
                for j in range(c, k):
                    v[r * k + j] -= f * v[c * k + j]
                v[kk + r] -= f * v[kk + c]
    for r in range(k - 1, -1, -1):
        acc = v[kk + r]
        for j in range(r + 1, k):
            acc -= v[r * k + j] * v[kk + j]
        v[kk + r] = acc / v[r * k + r]
    return True


# stage kinds (column STAGE_KIND of the stage table `st`)
STAGE_LINEAR, STAGE_NEWTON, STAGE_NEWTON_FD = 0, 1, 2
STAGE_KIND = 4
NEWTON_ITER = 60                  # as compiler.stages.NewtonStage.run


@njit(cache=True, error_model="numpy")
def _newton(row, k, o, st_slots, W, buf):
    """A torn nonlinear loop residual(W) = 0 for W[st_slots[o:o + k]] by Newton's method from the values W
    holds, as `compiler.stages.NewtonStage.run` iterates: the compiled Jacobian (kind STAGE_NEWTON) or forward
    differences with steps 1e-7 (1 + |z_j|) (STAGE_NEWTON_FD), the step from `_solve` (the arithmetic of
    `_small_solve`, which the Python stage also uses up to 4 unknowns), done when every |dz| <= 1e-12 (1 + |z|).
    buf: [J (k*k) | -r, then dz (k) | r (k) | perturbed r (k)]. False when the matrix is singular, a step is
    not finite or the iteration does not converge: the Python stage then decides (its minimum-norm steps,
    its errors)."""
    kk = k * k
    r = buf[kk + k:kk + 2 * k]
    rp = buf[kk + 2 * k:kk + 3 * k]
    for _ in range(NEWTON_ITER):
        call_llvm(row[0], r, W, row[1])
        if row[STAGE_KIND] == STAGE_NEWTON:
            call_llvm(row[2], buf, W, row[3])
        else:
            for j in range(k):
                sj = st_slots[o + j]
                zj = W[sj]
                h = 1e-7 * (1.0 + abs(zj))
                W[sj] = zj + h
                call_llvm(row[0], rp, W, row[1])
                W[sj] = zj
                for i in range(k):
                    buf[i * k + j] = (rp[i] - r[i]) / h
        for i in range(k):
            buf[kk + i] = -r[i]
        if not _solve(buf, k):
            return False
        done = True
        for i in range(k):
            dz = buf[kk + i]
            if not math.isfinite(dz):
                return False
            si = st_slots[o + i]
            z = W[si] + dz
            W[si] = z
            if not abs(dz) <= 1e-12 * (1.0 + abs(z)):
                done = False
        if done:
            return True
    return False


@njit(cache=True, error_model="numpy")
def evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
    """[x' | guards | relations] at (t, y) into `out`: the stages, then the final function. W is the work
    vector [t, t_mid | x | u | p | d | z]; fin = (address, user data, outputs, buffer size); st: one row per
    stage, (function address, user data, Jacobian address, user data, kind): a linear stage's function gives
    [A | b] (solved by `_solve`), a Newton stage's its residual (`_newton`). False when a stage's matrix is
    singular or its iteration fails (the Python path then decides what to do)."""
    W[0] = t
    for i in range(y.size):
        W[2 + i] = y[i]
    for s in range(st_k.size):
        k = st_k[s]
        o = st_off[s]
        if st[s, STAGE_KIND] != STAGE_LINEAR:
            if not _newton(st[s], k, o, st_slots, W, buf):
                return False
            continue
        call_llvm(st[s, 0], buf, W, st[s, 1])
        if not _solve(buf, k):
            return False
        for i in range(k):
            W[st_slots[o + i]] = buf[k * k + i]
    call_llvm(fin[0], out, W, fin[1])
    return True


@njit(cache=True, error_model="numpy")
def _guard_values(out, gk, gv0, gz, g):
    for i in range(gk.size):
        v = out[gk[i]] - gv0[i]
        g[i] = v if v != 0.0 else gz[i]


@njit(cache=True, error_model="numpy")
def _dense(Q, t_old, h, y_old, tt, y):
    x = (tt - t_old) / h
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    for i in range(y.size):
        y[i] = h * (Q[i, 0] * x + Q[i, 1] * x2 + Q[i, 2] * x3 + Q[i, 3] * x4) + y_old[i]


@njit(cache=True, error_model="numpy")
def _interp(kind, Q, t_old, h, y_old, tt, y):
    """The dense output of one step at tt into y. kind RK45: the quartic of Q (n x 4) on (t_old, t_old + h);
    kind BDF: the backward-difference interpolant of Q = D[:order + 1] (rows) through t_old, t_old - h, ...,
    t_old - order h (t_old is then the step's end, as in bdf._BDFDenseOutput)."""
    if kind == RK:
        _dense(Q, t_old, h, y_old, tt, y)
        return
    for i in range(y.size):
        y[i] = Q[0, i]
    p = 1.0
    for j in range(1, Q.shape[0]):
        p *= (tt - t_old + h * (j - 1)) / (h * j)
        for i in range(y.size):
            y[i] += Q[j, i] * p


@njit(cache=True, error_model="numpy")
def _guard_at(kind, tt, k, Q, t_old, h, y_old, yb, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz):
    """Guard k on the dense output at tt (NaN where a stage is singular)."""
    _interp(kind, Q, t_old, h, y_old, tt, yb)
    if not evaluate(tt, yb, W, fin, st, st_k, st_off, st_slots, buf, out):
        return np.nan
    v = out[gk[k]] - gv0[k]
    return v if v != 0.0 else gz[k]


@njit(cache=True, error_model="numpy")
def _root(kind, k, direction, a, b, ga, gb, Q, t_old, h, y_old, yb, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz):
    """Brent's method for guard k on (a, b) with the end values ga, gb (scipy's brentq, xtol = rtol = 4 eps,
    100 iterations), then moved just past the crossing (at most 64 ulps towards b, as
    `crossings.past_crossing`)."""
    xtol = 4 * EPS
    rtol = 4 * EPS
    xpre, xcur = a, b
    fpre, fcur = ga, gb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    root = xcur
    if fpre == 0.0:
        root = xpre
    elif fcur == 0.0:
        root = xcur
    else:
        for _ in range(100):
            if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
                xblk = xpre
                fblk = fpre
                spre = scur = xcur - xpre
            if abs(fblk) < abs(fcur):
                xpre = xcur
                xcur = xblk
                xblk = xpre
                fpre = fcur
                fcur = fblk
                fblk = fpre
            delta = (xtol + rtol * abs(xcur)) / 2
            sbis = (xblk - xcur) / 2
            if fcur == 0.0 or abs(sbis) < delta:
                break
            if abs(spre) > delta and abs(fcur) < abs(fpre):
                if xpre == xblk:
                    stry = -fcur * (xcur - xpre) / (fcur - fpre)
                else:
                    dpre = (fpre - fcur) / (xpre - xcur)
                    dblk = (fblk - fcur) / (xblk - xcur)
                    stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
                if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                    spre = scur
                    scur = stry
                else:
                    spre = sbis
                    scur = sbis
            else:
                spre = sbis
                scur = sbis
            xpre = xcur
            fpre = fcur
            if abs(scur) > delta:
                xcur += scur
            else:
                xcur += delta if sbis > 0 else -delta
            if xcur == a:
                fcur = ga
            elif xcur == b:
                fcur = gb
            else:
                fcur = _guard_at(kind, xcur, k, Q, t_old, h, y_old, yb, W, fin, st, st_k, st_off, st_slots, buf, out,
                                 gk, gv0, gz)
        root = xcur
    # just past the crossing
    if root == a or direction == 0:
        return root
    d = direction
    r = root
    for _ in range(64):
        if r == a:
            v = ga
        elif r == b:
            v = gb
        else:
            v = _guard_at(kind, r, k, Q, t_old, h, y_old, yb, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz)
        if (d > 0 and v > 0) or (d < 0 and v < 0) or r >= b:
            return r
        r = np.nextafter(r, b)
    return root


@njit(cache=True, error_model="numpy")
def _active(gm, ia, ib, gdir, i):
    """Guard i changes sign in its direction between the samples ia and ib of gm (rows: samples)."""
    a = gm[ia, i]
    b = gm[ib, i]
    up = a <= 0 and b >= 0
    down = a >= 0 and b <= 0
    d = gdir[i]
    return (up and d > 0) or (down and d < 0) or ((up or down) and d == 0)


@njit(cache=True, error_model="numpy")
def _curved(ga, gm, gb):
    for i in range(ga.size):
        dev = abs(gm[i] - 0.5 * (ga[i] + gb[i]))
        near = min(min(abs(ga[i]), abs(gm[i])), abs(gb[i]))
        if dev > 0.25 * near:
            return True
    return False


@njit(cache=True, error_model="numpy")
def _rms(v):
    return math.sqrt(np.dot(v, v)) / v.size ** 0.5


@njit(cache=True, error_model="numpy")
def _scan(kind, Q, t_old, hh, y_old, t, g_old, g_new, gm, tg, have, stack, yb, W, fin, st, st_k, st_off, st_slots,
          buf, out, gk, gv0, gz, gdir, t_hit):
    """The guards inside the step from t_old to t (values g_old, g_new at its ends): the midpoint, halved again
    where a guard bends towards 0 (`crossings`), then Brent's root of the first active guard on the first
    sub-interval with a crossing. Returns (guard index, its crossing instant), (-1, t) when none crosses,
    (-2, t) when a stage's matrix is singular. t_hit[1] counts the samples."""
    m = gk.size
    have[:] = False
    tg[0] = t_old
    tg[GRID] = t
    gm[0] = g_old
    gm[GRID] = g_new
    have[0] = True
    have[GRID] = True
    if t > t_old:
        stack[0, 0], stack[0, 1], stack[0, 2] = 0, GRID, REFINE_DEPTH
        top = 1
        while top > 0:
            top -= 1
            lo, hi, depth = stack[top, 0], stack[top, 1], stack[top, 2]
            mid = (lo + hi) // 2
            tm = 0.5 * (tg[lo] + tg[hi])
            if not (tg[lo] < tm < tg[hi]):
                continue
            tg[mid] = tm
            _interp(kind, Q, t_old if kind == RK else t, hh, y_old, tm, yb)
            if not evaluate(tm, yb, W, fin, st, st_k, st_off, st_slots, buf, out):
                return -2, t
            _guard_values(out, gk, gv0, gz, gm[mid])
            t_hit[1] += 1.0
            have[mid] = True
            if depth > 1 and _curved(gm[lo], gm[mid], gm[hi]):
                stack[top, 0], stack[top, 1], stack[top, 2] = lo, mid, depth - 1
                stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = mid, hi, depth - 1
                top += 2
    ia = 0
    for ib in range(1, GRID + 1):
        if not have[ib]:
            continue
        best_t = np.inf
        best_k = -1
        for k in range(m):
            if _active(gm, ia, ib, gdir, k):
                r = _root(kind, k, gdir[k], tg[ia], tg[ib], gm[ia, k], gm[ib, k], Q, t_old if kind == RK else t, hh,
                          y_old, yb, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz)
                if r < best_t:
                    best_t = r
                    best_k = k
        if best_k >= 0:
            return best_k, best_t
        ia = ib
    return -1, t


@njit(cache=True, error_model="numpy")
def segment(W, fin, st, st_k, st_off, st_slots, y0, t0, t_bound, rtol, atol, max_step, h_in,
            gk, gv0, gz, gdir, teval, teval_i, T_out, Y_out, n_out, y_end, t_hit, steps0, carry, carried):
    """Integrate from (t0, y0) towards t_bound until the first guard crossing, as
    `segment.solve_segment(..., sample_guards=True)` does with the guards as its terminal events.

    Outputs: T_out[n_out:], Y_out[n_out:] (every step end, or the points of `teval` when it is not empty,
    starting at index teval_i); y_end: the state reached; t_hit[0]: the crossing instant, t_hit[1]: incremented
    by the number of inner guard samples. Returns
    (status, n_out, t reached, next |h|, rhs calls, steps, guard index that fired or -1, teval_i).
    Status: REACHED, EVENT, TOO_SMALL (step size underflow), FULL (T_out is full, or the segment's steps,
    steps0 taken before this call, reached a multiple of STALL_STEPS, where the caller checks that it is not
    stalled, as the Python segments check: call again from the state reached with h_in = the returned |h|),
    UNSOLVED (a stage's matrix was singular: nothing is trusted). At FULL the derivative and the guards at
    the state reached are kept in carry (n + m values) and carried[0] set to 1: the next call starts from them
    without evaluating that point again (so a call that ran out of rows continues as if it had not: the same
    evaluations, counts and, for Newton loops that start from their last solution, values); with carried[0] = 0
    a call evaluates its start."""
    n = y0.size
    m = gk.size
    out = np.empty(fin[2])
    buf = np.empty(max(fin[3], 1))
    yb = np.empty(n)
    y = y0.copy()
    t = t0
    nfev = 0
    nsteps = 0
    fired = -1
    K = np.empty((7, n))
    ys = np.empty(n)                # a stage's state
    y_new = np.empty(n)             # the step's end (its buffer changes places with y's when it is accepted)
    f_new = np.empty(n)
    Q = np.empty((n, 4))            # the step's dense output
    # the step's start: derivative and guards (kept from the call that ran out of rows here)
    g_old = np.empty(m)
    if carried[0] == 1:
        carried[0] = 0
        f = carry[:n].copy()
        g_old[:] = carry[n:n + m]
    else:
        if not evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
            return UNSOLVED, n_out, t, 0.0, nfev, nsteps, -1, teval_i
        nfev += 1
        f = out[:n].copy()
        _guard_values(out, gk, gv0, gz, g_old)
    rtol = max(rtol, 100 * EPS)
    h_abs = h_in
    if h_abs <= 0.0:
        # scipy's select_initial_step (order 4)
        length = abs(t_bound - t)
        if n == 0:
            h_abs = np.inf
        elif length == 0.0:
            h_abs = 0.0
        else:
            scale = atol + np.abs(y) * rtol
            d0 = _rms(y / scale)
            d1 = _rms(f / scale)
            h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
            h0 = min(h0, length)
            if not evaluate(t + h0, y + h0 * f, W, fin, st, st_k, st_off, st_slots, buf, out):
                return UNSOLVED, n_out, t, 0.0, nfev, nsteps, -1, teval_i
            nfev += 1
            d2 = _rms((out[:n] - f) / scale) / h0
            if d1 <= 1e-15 and d2 <= 1e-15:
                h1 = max(1e-6, h0 * 1e-3)
            else:
                h1 = (0.01 / max(d1, d2)) ** (1 / 5)
            h_abs = min(min(100 * h0, h1), min(length, max_step))
    gm = np.empty((GRID + 1, m))
    tg = np.empty(GRID + 1)
    have = np.zeros(GRID + 1, dtype=np.bool_)
    stack = np.empty((2 * GRID + 2, 3), dtype=np.int64)
    g_new = np.empty(m)
    status = 99
    if t == t_bound:
        status = REACHED
    cap = T_out.size
    use_teval = teval.size > 0
    while status == 99:
        if (not use_teval and n_out >= cap) or (nsteps > 0 and (steps0 + nsteps) % STALL_STEPS == 0):
            status = FULL               # (the caller checks that the segment is not stalled)
            carry[:n] = f
            carry[n:n + m] = g_old
            carried[0] = 1
            break
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        ok = True
        while True:
            if h_abs < min_step:
                status = TOO_SMALL
                break
            t_new = t + h_abs
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, 6):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    ys[i] = y[i] + acc * h
                if not evaluate(t + C[s] * h, ys, W, fin, st, st_k, st_off, st_slots, buf, out):
                    ok = False
                    break
                K[s] = out[:n]
            if not ok:
                break
            for i in range(n):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * B[j]
                y_new[i] = y[i] + h * acc
            if not evaluate(t + h, y_new, W, fin, st, st_k, st_off, st_slots, buf, out):
                ok = False
                break
            f_new[:] = out[:n]
            _guard_values(out, gk, gv0, gz, g_new)      # the guards at the step's end, if it is accepted
            K[6] = f_new
            nfev += 6
            sq = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * E[j]
                sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
                e = acc * h / sc
                sq += e * e
            err = math.sqrt(sq) / n ** 0.5 if n else 0.0
            if err < 1:
                if err == 0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** EXPONENT)
            rejected = True
        if not ok:
            return UNSOLVED, n_out, t, h_abs, nfev, nsteps, -1, teval_i
        if status == TOO_SMALL:
            break
        nsteps += 1
        t_old = t
        y_old = y
        if m and t_old + h != t_new:
            # the guards at the step's end are taken at t_new (the last evaluation was at t + h)
            if not evaluate(t_new, y_new, W, fin, st, st_k, st_off, st_slots, buf, out):
                return UNSOLVED, n_out, t_old, h_abs, nfev, nsteps, -1, teval_i
            _guard_values(out, gk, gv0, gz, g_new)
        # y_old keeps the step's start for the dense output; its buffer takes the next step's end
        t = t_new
        y, y_new = y_new, y
        f, f_new = f_new, f
        if t == t_bound:
            status = REACHED
        # dense output Q = K^T P
        for i in range(n):
            for c in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * P[j, c]
                Q[i, c] = acc
        hh = t - t_old
        t_stop = t
        if m:
            fired_k, t_stop = _scan(RK, Q, t_old, hh, y_old, t, g_old, g_new, gm, tg, have, stack, yb, W, fin, st,
                                    st_k, st_off, st_slots, buf, out, gk, gv0, gz, gdir, t_hit)
            if fired_k == -2:
                return UNSOLVED, n_out, t_old, h_abs, nfev, nsteps, -1, teval_i
            if fired_k >= 0:
                fired = fired_k
                _dense(Q, t_old, hh, y_old, t_stop, y_end)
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
                    yb[:] = y            # the step's state (as the Python segment gives it)
                else:
                    _dense(Q, t_old, hh, y_old, teval[teval_i], yb)
                T_out[n_out] = teval[teval_i]
                Y_out[n_out] = yb
                n_out += 1
                teval_i += 1
        if status == EVENT:
            t = t_stop
            t_hit[0] = t_stop
    y_end[:] = y
    return status, n_out, t, h_abs, nfev, nsteps, fired, teval_i


@njit(cache=True, error_model="numpy")
def make_toggle(r, t_at, y_at, mid, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz, gdir, rel_first,
                rel_w, grp_lo, grp_hi, guarded):
    """One toggle inside a kernel call at t_at (state y_at): relation r (its guard is gk[rel_first + r]; its
    discrete value W[rel_w[r]]) takes its other value, or with r = -1 (a time stop) none does; the time
    midpoint W[1] becomes `mid`; the point is evaluated into `out`; every guard's start offset (and the
    toggled relation's value at exactly 0 and direction) is set for the part after it, as
    `events.HybridRunner._guard_functions` sets them for a segment that starts there with no component just
    moved. Not made (W restored, the guards untouched, False returned) where the evaluation fails or is not
    finite, and with `guarded` where the point already lies beyond a guard the part after it would watch:
    an active mode guard above its round-off band, or a relation whose guard has the other sign than its
    value (at a time stop the inputs jump; the event loop's iteration, not the kernel, then decides there)."""
    m = gk.size
    n_full = fin[2]
    ws = rel_w[r] if r >= 0 else -1
    old_value = W[ws] if r >= 0 else 0.0
    old_mid = W[1]
    if r >= 0:
        W[ws] = 1.0 - old_value
    W[1] = mid
    ok = evaluate(t_at, y_at, W, fin, st, st_k, st_off, st_slots, buf, out)
    if ok:
        for i in range(n_full):
            if not math.isfinite(out[i]):
                ok = False
                break
    v0 = np.zeros(m)                  # the start offsets of the part after it
    beyond = False                    # a guard it would watch already crossed
    if ok:
        for i in range(rel_first):
            v = out[gk[i]]
            if v > 0.0:
                big = 1.0
                for j in range(grp_lo[i], grp_hi[i]):
                    if abs(out[j]) > big:
                        big = abs(out[j])
                if v <= 1e-9 * big:
                    v0[i] = v
                else:
                    beyond = True
        for i in range(rel_first, m):
            s0 = out[gk[i]]
            side = W[rel_w[i - rel_first]] == 1.0        # (true: its guard below 0)
            if (side and s0 > 0.0) or (not side and s0 < 0.0):
                v0[i] = s0
                beyond = True
    if not ok or (guarded and beyond):
        if r >= 0:
            W[ws] = old_value
        W[1] = old_mid
        return False
    if r >= 0:
        f = rel_first + r
        true_side = W[ws] == 1.0
        gz[f] = -1e-300 if true_side else 1e-300
        gdir[f] = 1.0 if true_side else -1.0
    gv0[:] = v0
    return True


@njit(cache=True, error_model="numpy")
def toggle_kind(status, fired, rel_first, t_hit, t_bound, bounds, b):
    """What a kernel call that ended with `status` at bound b of `bounds` toggles (`segment_toggling`,
    `_jit_bdf.bdf_segment_toggling`): (relation, instant, time midpoint after it, whether to refuse a point
    beyond a guard) for a relation's crossing before the bound, (-1, the bound, ...) for a time stop short of
    the last bound, else relation -2: nothing (a mode guard's crossing, the last bound, a crossing at the bound
    itself, which the event loop takes with the time stop)."""
    if status == EVENT and fired >= rel_first and t_hit[0] < t_bound:
        return fired - rel_first, t_hit[0], 0.5 * (t_hit[0] + t_bound), False
    if status == REACHED and b + 1 < bounds.size:
        return -1, t_bound, 0.5 * (t_bound + bounds[b + 1]), True
    return -2, 0.0, 0.0, False


@njit(cache=True, error_model="numpy")
def record_toggle(k, r, t_at, y_at, out, mid, row, nfev, samples, jev, nlu, gv0, gz, gdir, tog_row, tog_rel,
                  tog_t, tog_y, tog_full, tog_nfev, tog_samples, tog_guards, tog_mid, tog_counts):
    """Toggle k's record (see `segment_toggling`)."""
    tog_nfev[k] = nfev
    tog_samples[k] = samples
    tog_row[k] = row
    tog_rel[k] = r
    tog_t[k] = t_at
    tog_y[k] = y_at
    tog_full[k] = out
    tog_mid[k] = mid
    tog_counts[k, 0] = jev
    tog_counts[k, 1] = nlu
    if k < tog_guards.shape[0]:
        tog_guards[k, 0] = gv0
        tog_guards[k, 1] = gz
        tog_guards[k, 2] = gdir


@njit(cache=True, error_model="numpy")
def segment_toggling(W, fin, st, st_k, st_off, st_slots, y0, t0, bounds, rtol, atol, max_step, h_in,
                     gk, gv0, gz, gdir, teval, teval_i, T_out, Y_out, n_out, y_end, t_hit, carry, carried,
                     rel_first, rel_w, grp_lo, grp_hi, tog_row, tog_rel, tog_t, tog_y, tog_full, tog_nfev,
                     tog_samples, tog_guards, tog_mid, tog_counts, state):
    """`segment`, continued past the crossings of relation guards (guards rel_first, ... of gk; relation k's
    discrete value is W[rel_w[k]]) and past time stops: the segment runs to bounds[0], then on to bounds[1],
    and so on (the event loop's time events, the run's end last). At a relation's crossing the relation takes
    its other value; at a time stop the time midpoint W[1] moves on to the next part's; the point is
    evaluated there and the integration starts again from it as a new segment would (a fresh initial step,
    every guard's start offset computed from that evaluation, a toggled relation's guard watched in its new
    direction: `make_toggle`). A time stop where the point lies beyond a guard (an input jumped) is not
    passed: the call ends there, as `segment` ends at its bound. Each toggle is recorded (`record_toggle`):
    tog_row (the output row the next part starts at), tog_rel (the relation, -1 for a time stop), tog_t,
    tog_y (the state), tog_full (the evaluation after the toggle), tog_nfev and tog_samples (right-hand-side
    calls and inner guard samples before it, counted from the segment's start and t_hit[1]'s value),
    tog_guards (the guards' start offsets, values at exactly 0 and directions after it, (3, m) per toggle,
    where tog_guards has rows for it: for tests), tog_mid (the time midpoint after it), tog_counts (zero
    here; the BDF kernel's Jacobians and factorisations). The event loop then checks each toggle with its
    own decisions and keeps the run up to the first it would not have made (`HybridRunner._segment`). At
    most tog_row.size toggles; a toggle whose point does not evaluate to finite values is not made (the call
    ends at that crossing or stop, as `segment` does).

    state[0]: toggles made so far (in and out), state[1]: 1 when the next part's start row is still to be
    written (the output was full), state[2]: right-hand-side calls of the earlier calls for this segment (a
    full output ends a call: tog_nfev counts from the segment's start), state[3]: the bound the call runs to
    (an index into bounds), state[4]: the steps of the current part (since the last toggle: `segment`'s stall
    check counts them, and the caller's on FULL). carry, carried: `segment`'s (a new part evaluates its start).
    gv0, gz and gdir are changed in place (the caller passes copies).
    Returns what `segment` returns (the counts summed over the parts)."""
    n_full = fin[2]
    out = np.empty(n_full)
    buf = np.empty(max(fin[3], 1))
    y = y0.copy()
    t = t0
    h = h_in
    nfev = 0
    nsteps = 0
    while True:
        if state[1] == 1:
            if n_out >= T_out.size:
                y_end[:] = y
                state[2] += nfev
                return FULL, n_out, t, h, nfev, nsteps, -1, teval_i
            T_out[n_out] = t
            Y_out[n_out] = y
            n_out += 1
            state[1] = 0
        b = state[3]
        t_bound = bounds[b]
        status, n_out, t, h, f, s, fired, teval_i = segment(W, fin, st, st_k, st_off, st_slots, y, t, t_bound, rtol,
                                                             atol, max_step, h, gk, gv0, gz, gdir, teval, teval_i,
                                                             T_out, Y_out, n_out, y_end, t_hit, state[4], carry,
                                                             carried)
        nfev += f
        nsteps += s
        state[4] += s
        k = state[0]
        if k >= tog_row.size:
            state[2] += nfev
            return status, n_out, t, h, nfev, nsteps, fired, teval_i
        r, t_at, mid, guarded = toggle_kind(status, fired, rel_first, t_hit, t_bound, bounds, b)
        if r == -2:
            state[2] += nfev
            return status, n_out, t, h, nfev, nsteps, fired, teval_i
        if not make_toggle(r, t_at, y_end, mid, W, fin, st, st_k, st_off, st_slots, buf, out, gk, gv0, gz, gdir,
                           rel_first, rel_w, grp_lo, grp_hi, guarded):
            state[2] += nfev
            return status, n_out, t, h, nfev, nsteps, fired, teval_i
        # (the evaluation at the toggle is the event iteration's: not counted)
        record_toggle(k, r, t_at, y_end, out, mid, n_out, state[2] + nfev, t_hit[1], 0, 0, gv0, gz, gdir, tog_row,
                      tog_rel, tog_t, tog_y, tog_full, tog_nfev, tog_samples, tog_guards, tog_mid, tog_counts)
        state[0] = k + 1
        if r < 0:
            state[3] = b + 1
        state[4] = 0
        carried[0] = 0
        t = t_at
        y = y_end.copy()
        h = 0.0
        state[1] = 1


def depend_on_sources(namespace: dict, *modules) -> None:
    """Make the on-disk cache of the numba functions in `namespace` go stale when any of `modules`' source
    files changes, not only their own file. numba keys a cached function by its own file's stamp
    (modification time and size), but a kernel compiles the functions and constants it takes from other
    modules into itself: the BDF kernels hold `evaluate` and the guard scan of this module, these kernels
    the Dormand-Prince tableau of `segment`. Without this, editing one of those files leaves machine code of
    the old version in the other's cache, silently. Uses numba's cache index stamp (`IndexDataCacheFile.
    _source_stamp`, compared for equality when the index is loaded); where a numba version has no such
    attribute nothing changes, and `tests/core/test_jit.py` says so."""
    import hashlib
    import os
    extra = []
    for mod in modules:
        with open(mod.__file__, "rb") as f:
            extra.append((os.path.basename(mod.__file__), hashlib.sha256(f.read()).hexdigest()))
    for obj in list(namespace.values()):
        cf = getattr(getattr(obj, "_cache", None), "_cache_file", None)
        if cf is not None and hasattr(cf, "_source_stamp") and not getattr(cf, "_acausal_deps", False):
            cf._source_stamp = (cf._source_stamp, tuple(extra))
            cf._acausal_deps = True


from . import crossings as _crossings, segment as _segment_mod  # noqa: E402  (the modules read above)

depend_on_sources(globals(), _crossings, _segment_mod)
