"""The BDF kernel's sparse LU (`_jit_bdf._lu`, `_jit_bdf._factor`) against the dense loop it replaced, bit for bit:
the same pivots, the same values at every entry `_lu_solve` reads (the listed L and U nonzeros and the diagonal),
the same lists nz / cnt, the same result, on random sparse matrices with the awkward cases (forced pivoting, exact
cancellations, singular, NaN / inf, subnormal pivots) and on the Newton matrices of bundled models."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from numba import njit

from acausal.simulate import _jit_bdf as KB


@njit(cache=False, error_model="numpy")
def _lu_dense(M, piv, nz, cnt):
    """The dense reference: `_jit_bdf._lu` as it was before the sparse pattern (partial pivoting, first largest
    pivot, row updates over the pivot row's nonzero columns, nz / cnt listed by scanning every row)."""
    n = M.shape[0]
    cols = np.empty(n, dtype=np.int64)
    for c in range(n):
        p = c
        best = abs(M[c, c])
        for r in range(c + 1, n):
            if abs(M[r, c]) > best:
                best = abs(M[r, c])
                p = r
        piv[c] = p
        if M[p, c] == 0.0:
            return False
        if p != c:
            for j in range(n):
                tmp = M[c, j]
                M[c, j] = M[p, j]
                M[p, j] = tmp
        k = 0
        for j in range(c + 1, n):
            if M[c, j] != 0.0:
                cols[k] = j
                k += 1
        inv = 1.0 / M[c, c]
        for r in range(c + 1, n):
            f = M[r, c] * inv
            M[r, c] = f
            if f != 0.0:
                for q in range(k):
                    j = cols[q]
                    M[r, j] -= f * M[c, j]
    for r in range(n):
        k = 0
        for j in range(r):
            if M[r, j] != 0.0:
                nz[r, k] = j
                k += 1
        cnt[r, 0] = k
        for j in range(r + 1, n):
            if M[r, j] != 0.0:
                nz[r, k] = j
                k += 1
        cnt[r, 1] = k - cnt[r, 0]
    return True


@njit(cache=False, error_model="numpy")
def _factor_dense(J, c, M, piv, nz, cnt):
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            M[i, j] = -c * J[i, j]
        M[i, i] += 1.0
    return _lu_dense(M, piv, nz, cnt)


def _bits(a):
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


def _buffers(n):
    # stale contents on purpose: the factorisations must not depend on them
    return (np.full((n, n), 7.0), np.full(n, -1, dtype=np.int64), np.full((n, n), -1, dtype=np.int64),
            np.full((n, 2), -1, dtype=np.int64))


def _check(res, ref, rng, n_rhs=3):
    (ok, M, piv, nz, cnt), (ok0, M0, piv0, nz0, cnt0) = res, ref
    assert ok == ok0
    assert np.array_equal(piv, piv0)
    if not ok:
        return
    n = M.shape[0]
    assert np.array_equal(cnt, cnt0)
    for r in range(n):
        m = cnt0[r, 0] + cnt0[r, 1]
        assert np.array_equal(nz[r, :m], nz0[r, :m])
        idx = nz0[r, :m]
        assert np.array_equal(_bits(M[r, idx]), _bits(M0[r, idx]))
    assert np.array_equal(_bits(np.diag(M)), _bits(np.diag(M0)))
    for _ in range(n_rhs):
        b = rng.standard_normal(n)
        x, x0 = b.copy(), b.copy()
        KB._lu_solve(M, piv, nz, cnt, x)
        KB._lu_solve(M0, piv0, nz0, cnt0, x0)
        assert np.array_equal(_bits(x), _bits(x0))


def _compare_lu(A, rng):
    n = A.shape[0]
    out = []
    for lu in (KB._lu, _lu_dense):
        M, piv, nz, cnt = _buffers(n)
        M[:] = A
        ok = lu(M, piv, nz, cnt)
        out.append((ok, M, piv, nz, cnt))
    _check(out[0], out[1], rng)
    return out[0][0]


def _compare_factor(J, c, rng):
    n = J.shape[0]
    M, piv, nz, cnt = _buffers(n)
    C = np.zeros(4, dtype=np.int64)
    ok = KB._factor(J, c, M, piv, nz, cnt, C)
    assert C[KB.C_LU] == 1
    M0, piv0, nz0, cnt0 = _buffers(n)
    ok0 = _factor_dense(J, c, M0, piv0, nz0, cnt0)
    _check((ok, M, piv, nz, cnt), (ok0, M0, piv0, nz0, cnt0), rng)
    return ok


def _sparse(rng, n, density, diag=True, diag_scale=1.0, integers=False):
    mask = rng.random((n, n)) < density
    vals = rng.integers(-2, 3, (n, n)).astype(float) if integers else rng.standard_normal((n, n))
    A = np.where(mask, vals, 0.0)
    if diag:
        d = rng.integers(1, 3, n).astype(float) if integers else rng.standard_normal(n)
        A[np.arange(n), np.arange(n)] = diag_scale * d
    return A


SIZES = list(range(1, 21)) + [24, 31, 40, 50, 63, 64, 65, 74, 80]
DENSITIES = [0.01, 0.03, 0.1, 0.3, 0.6]


def test_random_sparse_matrices_bit_for_bit():
    rng = np.random.default_rng(20261218)
    n_true = n_false = 0
    for n in SIZES:
        for density in DENSITIES:
            for diag in (True, False):
                for diag_scale in (1.0, 1e-3):                 # 1e-3: off-diagonal pivots are chosen
                    ok = _compare_lu(_sparse(rng, n, density, diag, diag_scale), rng)
                    n_true += ok
                    n_false += not ok
    assert n_true > 100 and n_false > 10


def test_more_words_of_bits_and_empty():
    """Sizes beyond 128 (three and four words of bits per row), and n = 0."""
    rng = np.random.default_rng(8)
    for n in (127, 128, 129, 191, 192, 193, 250):
        for density in (0.01, 0.05):
            for diag_scale in (1.0, 1e-3):
                _compare_lu(_sparse(rng, n, density, True, diag_scale), rng)
                _compare_factor(_sparse(rng, n, density), 1e-3, rng)
    assert _compare_lu(np.zeros((0, 0)), rng)
    assert _compare_factor(np.zeros((0, 0)), 1e-4, rng)


def test_forced_pivoting_and_ties():
    rng = np.random.default_rng(1)
    for n in (2, 5, 17, 64, 65, 80):
        for density in (0.05, 0.2, 0.5):
            A = _sparse(rng, n, density, diag_scale=1e-8)
            A[rng.integers(0, n, n), rng.integers(0, n, n)] = 1e6     # large off-diagonal entries
            _compare_lu(A, rng)
            # ties: equal magnitudes of either sign, the first largest must win
            B = np.where(rng.random((n, n)) < density, rng.choice([-1.0, 1.0, -2.0, 2.0], (n, n)), 0.0)
            B[np.arange(n), np.arange(n)] = rng.choice([0.0, 1.0, -2.0], n)
            _compare_lu(B, rng)
            # signed zeros in the input
            Z = _sparse(rng, n, density)
            Z[rng.random((n, n)) < 0.3] = -0.0
            _compare_lu(Z, rng)


def test_exact_cancellations():
    """Small integer entries: eliminations often give exact zeros (fill that cancels, rows that become zero)."""
    rng = np.random.default_rng(2)
    for n in list(range(2, 30)) + [50, 74, 80]:
        for density in (0.05, 0.2, 0.5):
            for diag in (True, False):
                A = _sparse(rng, n, density, diag, integers=True)
                _compare_lu(A, rng)
                # duplicated (partial) rows: exact zeros after elimination, often singular
                B = A.copy()
                i, j = rng.integers(0, n, 2)
                B[j] = B[i]
                B[j, rng.integers(0, n)] += 1.0
                _compare_lu(B, rng)


def test_singular_matrices():
    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 10, 40, 74, 80):
        for density in (0.05, 0.3, 1.0):
            A = _sparse(rng, n, density)
            A[:, rng.integers(0, n)] = 0.0                      # a zero column
            assert not _compare_lu(A, rng)
            B = _sparse(rng, n, density)
            B[rng.integers(0, n)] = 0.0                         # a zero row
            assert not _compare_lu(B, rng)
    assert not _compare_lu(np.zeros((5, 5)), rng)


def test_nan_and_inf_entries():
    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 8, 20, 65, 80):
        for density in (0.05, 0.2, 0.6):
            for bad in (np.nan, np.inf, -np.inf):
                for where in ("off", "diag", "many"):
                    A = _sparse(rng, n, density)
                    if where == "off":
                        A[rng.integers(0, n), rng.integers(0, n)] = bad
                    elif where == "diag":
                        i = rng.integers(0, n)
                        A[i, i] = bad
                    else:
                        A[rng.random((n, n)) < 0.05] = bad
                    _compare_lu(A, rng)


def test_subnormal_and_huge_pivots():
    """A subnormal pivot makes 1 / pivot infinite: 0 * inv is NaN in the dense loop, for every row below."""
    rng = np.random.default_rng(5)
    tiny = 5e-324
    for n in (1, 2, 3, 10, 33, 70, 80):
        for density in (0.05, 0.2, 0.5):
            for value in (tiny, -tiny, 1e-310, 2.3e-308, 1e300, 1e308, -np.inf):
                A = _sparse(rng, n, density)
                c = rng.integers(0, n)
                A[c:, c] = 0.0
                A[c, c] = value
                _compare_lu(A, rng)
                B = _sparse(rng, n, density, diag_scale=0.0) if n > 1 else A.copy()
                B[rng.random((n, n)) < 0.1] = value
                _compare_lu(B, rng)


def test_factor_of_random_jacobians():
    rng = np.random.default_rng(6)
    for n in SIZES:
        for density in DENSITIES:
            J = _sparse(rng, n, density) * 10.0 ** rng.integers(-3, 7, (n, n))
            for c in (0.0, 1e-6, 1e-4, 1e-2, 1.0, 1e3):
                _compare_factor(J, c, rng)
    J = _sparse(rng, 12, 0.3)
    J[2, 3], J[4, 4] = np.nan, np.inf
    for c in (0.0, 1e-4, np.inf, np.nan):
        _compare_factor(J, c, rng)
    _compare_factor(np.diag(np.full(6, 1e4)), 1e-4, rng)            # I - c J with a zero diagonal: singular


def _newton_jacobians(name, n_states=3):
    """Dense Jacobians of the bundled model `name` at a few states of its simulation, built as the BDF kernel
    builds them (`JitSegments._jacobian` and `_jit_bdf._jacobian`)."""
    import acausal as ac
    from acausal.cli import simulate_kwargs
    from acausal.simulate import jit
    from acausal.simulate.evaluator import RhsEvaluator, parameter_vector

    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    cm = ac.compile_model(mod.model())
    res = ac.simulate(cm, t_end, **opts)
    num = cm.numeric
    n = num.n_states
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, parameter_vector(cm, None), {}, d0)
    js = jit.JitSegments(cm, ev)
    if num.stages:
        ev.attach_kernel(cm)
    jac, sj, jrows, jcols, jgroup, n_groups = js._jacobian()
    fin, st, st_k, st_off, st_slots = js.fin, js.st, js.st_k, js.st_off, js.st_slots
    buf, out, vals = np.zeros(int(fin[3])), np.zeros(int(fin[2])), np.empty(jrows.size)
    C = np.zeros(4, dtype=np.int64)
    out_J = []
    for i in np.linspace(1, len(res.t) - 2, n_states).astype(int):
        y = np.ascontiguousarray(res.x[:, i] if res.x.shape[0] == n else res.x[i], dtype=float)
        J = np.zeros((n, n))
        assert KB._jacobian(float(res.t[i]), y, J, jac, sj, jrows, jcols, jgroup, n_groups, np.full(n, 1e-8),
                            ev.W, fin, st, st_k, st_off, st_slots, buf, out, vals, C)
        out_J.append(J)
    return out_J


@pytest.mark.parametrize("name", ["dct_shift_15dof", "clutch_hydraulics"])
def test_newton_matrices_of_bundled_models(name):
    rng = np.random.default_rng(7)
    Js = _newton_jacobians(name)
    assert any(np.count_nonzero(J) for J in Js)
    for J in Js:
        for c in (1e-6, 1e-4, 1e-2):
            assert _compare_factor(J, c, rng)


def test_the_trailing_zero_count_without_numbas_intrinsic_is_the_same():
    """`_jit_bdf` takes numba's trailing-zero intrinsic from numba's internals, and a loop where a numba
    version does not have it there: both count the same on every single bit and on random words."""
    from numba import njit

    from acausal.simulate._jit_bdf import _trailing_zeros_loop, trailing_zeros

    @njit
    def both(words):
        out = np.empty((words.size, 2), dtype=np.int64)
        for i in range(words.size):
            out[i, 0] = np.int64(trailing_zeros(words[i]))
            out[i, 1] = _trailing_zeros_loop(words[i])
        return out
    rng = np.random.default_rng(3)
    words = np.concatenate([np.uint64(1) << np.arange(64, dtype=np.uint64),
                            rng.integers(1, 2 ** 63, 200, dtype=np.uint64) * np.uint64(2) + np.uint64(1),
                            rng.integers(1, 2 ** 40, 200, dtype=np.uint64) << np.uint64(17)])
    got = both(words)
    assert np.array_equal(got[:, 0], got[:, 1])
    assert np.array_equal(got[:64, 0], np.arange(64))
