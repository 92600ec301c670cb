"""Tests of `acausal.simulate.bdf.BDF`, the variable-order NDF/BDF solver, used through `scipy.integrate.solve_ivp`.

What is checked against what (nothing is compared with the solver's own output alone):

* linear stiff systems y' = A y: against the closed form Q exp(Lambda t) Q^-1 y0 (cross-checked against
  scipy.linalg.expm), at t_end, along the steps, in the dense output and at t_eval;
* Robertson's chemical kinetics: against scipy's Radau at rtol = 1e-12, and the conservation law
  y1 + y2 + y3 = 1 (a linear invariant, which a linear multistep method keeps);
* Van der Pol, mu = 1000: against scipy's Radau at rtol = 1e-10;
* the method itself: number of steps, right-hand-side calls (counted by a wrapper around fun, independent of
  the solver's own counters) and LU factorisations against scipy.integrate.BDF, which implements the same
  formulas (Shampine & Reichelt 1997); the highest order reached;
* linear solvers "dense" / "banded" / "sparse" and Jacobian paths (finite differences, dense / sparse
  callable, constant, jac_sparsity, jac_pattern + jac_values with repeated entries): against each other and
  against closed forms or DOP853 at rtol = 1e-13; "auto"'s choice against the known band of the pattern,
  also after a random permutation of the states (reverse Cuthill-McKee);
* events: against closed-form crossing times; backward integration: against closed forms;
* options (max_step, first_step, array atol, complex y0, finite-time blow-up) against their definitions;
* acausal.simulate(method="BDF"): against DOP853 at tight tolerance on a compiled chain of inertias.
"""

from __future__ import annotations


import numpy as np
import pytest
import scipy.integrate
from scipy import sparse
from scipy.integrate import DOP853, solve_ivp
from scipy.integrate import BDF as ScipyBDF
from scipy.linalg import expm

import acausal as ac
from acausal.simulate.bdf import BDF
from acausal.library.rotational import Fixed, Inertia, SpringDamper, Torque


# -- helpers --------------------------------------------------------------------------------------------------
class Counted:
    """A right-hand side that counts its calls (independent of the solver's nfev)."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, t, y):
        self.calls += 1
        return self.f(t, y)


def run_solver(solver):
    """Step an OdeSolver to its end; return (t, y (n, m), solver)."""
    ts, ys = [solver.t], [solver.y.copy()]
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise AssertionError(f"solver failed: {msg}")
        ts.append(solver.t)
        ys.append(solver.y.copy())
    return np.array(ts), np.array(ys).T, solver


def rel_max(actual, expected):
    return float(np.max(np.abs(np.asarray(actual) - expected)) / np.max(np.abs(expected)))


# -- problem: linear stiff system with eigenvalues -1 .. -1e4 -----------------------------------------------------
LAM = np.array([-1.0, -10.0, -100.0, -1e3, -1e4])
_Q = np.eye(5) + 0.3 * np.random.default_rng(1).standard_normal((5, 5))   # cond(Q) ~ 5
_QI = np.linalg.inv(_Q)
A5 = _Q @ np.diag(LAM) @ _QI
Y5 = np.array([1.0, 2.0, -1.0, 0.5, 1.5])
T5 = 2.0


def lin_exact(t, y0=Y5):
    """Closed form of y' = A5 y: Q exp(LAM t) Q^-1 y0, for scalar t -> (5,) or array t -> (5, m)."""
    t = np.asarray(t, dtype=float)
    c = _QI @ y0
    return _Q @ (np.exp(np.multiply.outer(LAM, t)) * (c if t.ndim == 0 else c[:, None]))


def lin_fun(t, y):
    return A5 @ y


def test_closed_form_helper_matches_expm():
    for t in (0.0, 1e-3, 0.7, T5):
        np.testing.assert_allclose(lin_exact(t), expm(A5 * t) @ Y5, rtol=1e-12, atol=1e-13)


# 1 -------------------------------------------------------------------------------------------------------------
# Global error of an adaptive solver is a small multiple of rtol; scipy's BDF reaches 0.1 .. 1.5 rtol here
# (this one 0.1 .. 2.1).
# A 10 rtol bound leaves margin for a correct solver and fails for broken error control.
LIN_BOUND = 10.0


@pytest.mark.parametrize("rtol", [1e-3, 1e-6, 1e-9])
@pytest.mark.parametrize("jac", ["analytic", "fd"])
def test_linear_stiff_against_closed_form(rtol, jac):
    kw = {"jac": A5} if jac == "analytic" else {}
    sol = solve_ivp(lin_fun, (0.0, T5), Y5, method=BDF, rtol=rtol, atol=1e-3 * rtol, **kw)
    assert sol.success, sol.message
    assert sol.t[-1] == T5
    exact = lin_exact(sol.t)
    assert rel_max(sol.y[:, -1], exact[:, -1]) <= LIN_BOUND * rtol
    # along every step (the error is measured against the solution's scale, max |y(t)| over the run)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(sol.y - exact)) <= LIN_BOUND * rtol * scale


# 2 -------------------------------------------------------------------------------------------------------------
def rob(t, y):
    y1, y2, y3 = y
    return np.array([-0.04 * y1 + 1e4 * y2 * y3, 0.04 * y1 - 1e4 * y2 * y3 - 3e7 * y2 * y2, 3e7 * y2 * y2])


def rob_jac(t, y):
    y1, y2, y3 = y
    return np.array([[-0.04, 1e4 * y3, 1e4 * y2],
                     [0.04, -1e4 * y3 - 6e7 * y2, -1e4 * y2],
                     [0.0, 6e7 * y2, 0.0]])


ROB_T = 1e2
ROB_Y0 = np.array([1.0, 0.0, 0.0])
ROB_TEVAL = np.concatenate([[0.0], np.logspace(-5, 2, 22)])
ROB_TEVAL[-1] = ROB_T


def rob_atol(rtol):
    return np.array([1e-4, 1e-10, 1e-4]) * rtol        # y2 is ~1e-5 at most


@pytest.fixture(scope="module")
def rob_ref():
    ref = solve_ivp(rob, (0.0, ROB_T), ROB_Y0, method="Radau", rtol=1e-12, atol=[1e-16, 1e-22, 1e-16],
                    jac=rob_jac, t_eval=ROB_TEVAL)
    assert ref.success
    return ref.y


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
@pytest.mark.parametrize("jac", ["analytic", "fd"])
def test_robertson_against_radau(rob_ref, rtol, jac):
    kw = {"jac": rob_jac} if jac == "analytic" else {}
    atol = rob_atol(rtol)
    sol = solve_ivp(rob, (0.0, ROB_T), ROB_Y0, method=BDF, rtol=rtol, atol=atol, t_eval=ROB_TEVAL, **kw)
    assert sol.success, sol.message
    # relative error at the end (all three components are well away from zero there); scipy's BDF: <= 2.6 rtol
    assert np.max(np.abs(sol.y[:, -1] - rob_ref[:, -1]) / np.abs(rob_ref[:, -1])) <= 10 * rtol
    # at all output times, in the solver's own error weights (atol + rtol |y|)
    w = atol[:, None] + rtol * np.abs(rob_ref)
    assert np.max(np.abs(sol.y - rob_ref) / w) <= 20
    # the linear invariant: BDF keeps it up to round-off (the analytic Jacobian's columns sum to 0 exactly;
    # with finite differences only up to the difference error, times the small Newton corrections)
    drift = np.max(np.abs(sol.y.sum(axis=0) - 1.0))
    assert drift <= (1e-13 if jac == "analytic" else 1e-10)


# 3 -------------------------------------------------------------------------------------------------------------
MU = 1000.0
VDP_T = 2000.0               # > one period (about (3 - 2 ln 2) mu = 1614), ends on a slow branch
VDP_Y0 = np.array([2.0, 0.0])
VDP_TEVAL = np.linspace(0.0, VDP_T, 41)


def vdp(t, y):
    return np.array([y[1], MU * (1.0 - y[0] ** 2) * y[1] - y[0]])


def vdp_jac(t, y):
    return np.array([[0.0, 1.0], [-2.0 * MU * y[0] * y[1] - 1.0, MU * (1.0 - y[0] ** 2)]])


@pytest.fixture(scope="module")
def vdp_ref():
    ref = solve_ivp(vdp, (0.0, VDP_T), VDP_Y0, method="Radau", rtol=1e-10, atol=1e-10, jac=vdp_jac,
                    dense_output=True)
    assert ref.success
    return ref


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_van_der_pol_against_radau(vdp_ref, rtol):
    sol = solve_ivp(vdp, (0.0, VDP_T), VDP_Y0, method=BDF, rtol=rtol, atol=rtol, jac=vdp_jac)
    assert sol.success, sol.message
    # the global error on this problem is amplified by the relaxation jumps (phase error): scipy's BDF ends
    # 62, 112, 199 rtol away from the reference in y1 for rtol = 1e-4, 1e-6, 1e-8
    assert abs(sol.y[0, -1] - vdp_ref.y[0, -1]) <= 500 * rtol
    # the slow-branch speed y2 ~ -y1 / (mu (y1^2 - 1)) ~ 1e-3: relative to that scale
    assert abs(sol.y[1, -1] - vdp_ref.y[1, -1]) <= 500 * rtol * abs(vdp_ref.y[1, -1])
    # it passed through both relaxation jumps (|y1| > 1.9 on both branches)
    assert sol.y[0].min() < -1.9 and sol.y[0].max() > 1.9


# 4 -------------------------------------------------------------------------------------------------------------
LIKE_CASES = [
    ("linear", 1e-3), ("linear", 1e-6), ("linear", 1e-9),
    ("robertson", 1e-4), ("robertson", 1e-8),
    ("vdp", 1e-4), ("vdp", 1e-7),
]


def like_problem(name, rtol):
    if name == "linear":
        return lin_fun, (0.0, T5), Y5, dict(rtol=rtol, atol=1e-3 * rtol, jac=lambda t, y: A5)
    if name == "robertson":
        return rob, (0.0, ROB_T), ROB_Y0, dict(rtol=rtol, atol=rob_atol(rtol), jac=rob_jac)
    return vdp, (0.0, VDP_T), VDP_Y0, dict(rtol=rtol, atol=rtol, jac=vdp_jac)


@pytest.mark.parametrize("name, rtol", LIKE_CASES)
def test_same_method_as_scipy_bdf(name, rtol):
    """Same formulas and step/order control as scipy's BDF: about the same steps, calls and LUs."""
    f, span, y0, kw = like_problem(name, rtol)
    fa, fb = Counted(f), Counted(f)
    ours = solve_ivp(fa, span, y0, method=BDF, **kw)
    ref = solve_ivp(fb, span, y0, method=ScipyBDF, **kw)
    assert ours.success and ref.success
    n_ours, n_ref = len(ours.t), len(ref.t)
    assert abs(n_ours - n_ref) <= 0.3 * n_ref, (n_ours, n_ref)
    assert abs(fa.calls - fb.calls) <= 0.3 * fb.calls, (fa.calls, fb.calls)
    assert ours.nlu <= 1.5 * ref.nlu + 5, (ours.nlu, ref.nlu)
    # the solver's own count is the number of calls of fun
    assert ours.nfev == fa.calls


@pytest.mark.parametrize("rtol, min_order", [(1e-3, 3), (1e-9, 5)])
def test_orders_used(rtol, min_order):
    """The order goes up on a smooth problem (a first-order-only solver fails), never beyond 5."""
    ours = BDF(lin_fun, 0.0, Y5, T5, rtol=rtol, atol=1e-3 * rtol, jac=A5)
    ref = ScipyBDF(lin_fun, 0.0, Y5, T5, rtol=rtol, atol=1e-3 * rtol, jac=A5)
    orders = {"ours": [], "ref": []}
    for key, s in (("ours", ours), ("ref", ref)):
        while s.status == "running":
            s.step()
            orders[key].append(s.order)
    assert ours.status == "finished"
    assert set(orders["ours"]) <= {1, 2, 3, 4, 5}
    assert max(orders["ours"]) >= min_order
    assert max(orders["ours"]) == max(orders["ref"])
    # share of steps at the highest order: the same order control as scipy's
    hi = max(orders["ref"])
    share = [np.mean(np.array(orders[k]) == hi) for k in ("ours", "ref")]
    assert abs(share[0] - share[1]) <= 0.15, share


# 5 -------------------------------------------------------------------------------------------------------------
N_MASS = 50


def chain_matrix(n=N_MASS, k=1e4, c=50.0, m=1.0):
    """Masses between two walls joined by springs k and dampers c, state [x1, v1, x2, v2, ...]: band (3, 2)."""
    L = 2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    A = np.zeros((2 * n, 2 * n))
    A[0::2, 1::2] = np.eye(n)
    A[1::2, 0::2] = -k / m * L
    A[1::2, 1::2] = -c / m * L
    return A


AC = chain_matrix()
ACS = sparse.csr_matrix(AC)
YC = np.zeros(2 * N_MASS)
YC[0] = 0.01                    # first mass displaced
YC[2 * 25 + 1] = 1.0            # mass 25 given a speed
TC = 1.0
YC_EXACT = expm(AC * TC) @ YC
CHAIN_RTOL = 1e-6


def pattern_of(M):
    S = sparse.coo_matrix(M)
    return S.row, S.col


def chain_solver(linear_solver, A=AC, y0=YC, how="pattern", **kw):
    fun = lambda t, y: A @ y                                            # noqa: E731
    if how == "pattern":
        rows, cols = pattern_of(A)
        vals = A[rows, cols]
        kw.update(jac_pattern=(rows, cols), jac_values=lambda t, y: vals)
    elif how == "sparsity":
        kw.update(jac_sparsity=A != 0)
    elif how == "sparse":
        kw.update(jac=lambda t, y: sparse.csr_matrix(A))
    return BDF(fun, 0.0, y0, TC, rtol=CHAIN_RTOL, atol=1e-3 * CHAIN_RTOL, linear_solver=linear_solver, **kw)


@pytest.fixture(scope="module")
def chain_runs():
    return {ls: run_solver(chain_solver(ls)) for ls in ("dense", "banded", "sparse", "auto")}


def test_chain_matrix_band():
    r, c = pattern_of(AC)
    assert (np.max(r - c), np.max(c - r)) == (3, 2)


@pytest.mark.parametrize("ls", ["dense", "banded", "sparse", "auto"])
def test_linear_solvers_against_expm(chain_runs, ls):
    t, y, s = chain_runs[ls]
    assert t[-1] == TC
    # scipy's BDF: 8 rtol on this lightly damped chain (slow modes ring at ~6 rad/s)
    assert rel_max(y[:, -1], YC_EXACT) <= 30 * CHAIN_RTOL
    assert s.linear_solver == (ls if ls != "auto" else "banded")


def test_linear_solvers_agree(chain_runs):
    td, yd, _ = chain_runs["dense"]
    for ls in ("banded", "sparse", "auto"):
        t, y, _ = chain_runs[ls]
        # the same Newton systems solved by different LUs: the same steps (up to round-off in the error
        # estimate, a difference of nearly equal numbers, passed on to the step sizes) and the same end values
        assert len(t) == len(td), ls
        assert np.max(np.abs(t - td)) <= 1e-8 * TC, ls
        assert rel_max(y[:, -1], yd[:, -1]) <= 1e-12, ls


def test_auto_bandwidth(chain_runs):
    _, _, s = chain_runs["auto"]
    assert s.linear_solver == "banded"
    assert tuple(s.bandwidth) == (3, 2)        # RCM can't narrow it (a speed state couples to 5 others)
    _, _, s = chain_runs["banded"]
    assert max(s.bandwidth) <= 3
    for ls in ("dense", "sparse"):
        assert chain_runs[ls][2].bandwidth is None


@pytest.mark.parametrize("how", ["pattern", "sparsity"])
def test_auto_banded_after_random_permutation(chain_runs, how):
    """States shuffled: the pattern's band is ~n wide; RCM restores a narrow band and auto picks banded."""
    p = np.random.default_rng(0).permutation(2 * N_MASS)
    Ap = AC[np.ix_(p, p)]               # z = y[p]: z' = A[p][:, p] z
    r, c = pattern_of(Ap)
    assert max(np.max(r - c), np.max(c - r)) > 50      # the permutation really widened the band
    t, z, s = run_solver(chain_solver("auto", A=Ap, y0=YC[p], how=how))
    assert s.linear_solver == "banded"
    kl, ku = s.bandwidth
    assert kl + ku <= 8, s.bandwidth                   # optimal symmetric band is 3
    y = np.empty_like(z)
    y[p] = z
    assert rel_max(y[:, -1], YC_EXACT) <= 30 * CHAIN_RTOL
    td, yd, _ = chain_runs["dense"]
    # same Jacobian (exact, or differences exact up to round-off for a linear f), same Newton systems up to
    # the ordering: the same steps and end values
    assert len(t) == len(td)
    assert rel_max(y[:, -1], yd[:, -1]) <= 1e-10


def test_linear_solver_through_solve_ivp():
    for ls in ("dense", "banded", "sparse"):
        sol = solve_ivp(lambda t, y: AC @ y, (0.0, TC), YC, method=BDF, rtol=CHAIN_RTOL, atol=1e-3 * CHAIN_RTOL,
                        jac_sparsity=AC != 0, linear_solver=ls)
        assert sol.success
        assert rel_max(sol.y[:, -1], YC_EXACT) <= 30 * CHAIN_RTOL


def test_auto_picks_dense_for_small_full_jacobian():
    s = BDF(lin_fun, 0.0, Y5, T5, rtol=1e-6, atol=1e-9, jac=A5)
    run_solver(s)
    assert s.linear_solver == "dense" and s.bandwidth is None


def test_auto_picks_sparse_for_large_wide_pattern():
    """A random sparse coupling of 300 states: no ordering gives a narrow band; SuperLU is used."""
    n = 300
    rng = np.random.default_rng(3)
    M = sparse.random(n, n, density=3.0 / n, random_state=rng, data_rvs=lambda k: rng.uniform(-1, 1, k))
    M = (M - sparse.diags(np.asarray(abs(M).sum(axis=1)).ravel() + rng.uniform(1.0, 1e3, n))).tocsr()
    Md = M.toarray()
    y0 = rng.uniform(-1, 1, n)
    rows, cols = pattern_of(M)
    vals = Md[rows, cols]
    s = BDF(lambda t, y: M @ y, 0.0, y0, 0.5, rtol=1e-6, atol=1e-9, jac_pattern=(rows, cols),
            jac_values=lambda t, y: vals)
    t, y, s = run_solver(s)
    assert s.linear_solver == "sparse" and s.bandwidth is None
    assert rel_max(y[:, -1], expm(Md * 0.5) @ y0) <= 10 * 1e-6


# 6 -------------------------------------------------------------------------------------------------------------
# 1-D Brusselator (Hairer & Wanner II, IV.1), N grid points, state interleaved [u1, v1, u2, v2, ...]
NB = 40
ALPHA = 0.02
DB = ALPHA * (NB + 1) ** 2
_xb = np.arange(1, NB + 1) / (NB + 1)
YB = np.empty(2 * NB)
YB[0::2] = 1.0 + np.sin(2 * np.pi * _xb)
YB[1::2] = 3.0
TB = 5.0
BRUSS_RTOL = 1e-6


def bruss(t, y):
    u, v = y[0::2], y[1::2]
    up = np.concatenate(([1.0], u, [1.0]))
    vp = np.concatenate(([3.0], v, [3.0]))
    out = np.empty_like(y)
    out[0::2] = 1.0 + u * u * v - 4.0 * u + DB * (up[:-2] - 2.0 * u + up[2:])
    out[1::2] = 3.0 * u - u * u * v + DB * (vp[:-2] - 2.0 * v + vp[2:])
    return out


_iu = 2 * np.arange(NB)
_iv = _iu + 1
# the diagonal appears twice (diffusion and reaction): repeated entries that must be summed
B_ROWS = np.concatenate([_iu, _iv, _iu[1:], _iu[:-1], _iv[1:], _iv[:-1], _iu, _iu, _iv, _iv])
B_COLS = np.concatenate([_iu, _iv, _iu[:-1], _iu[1:], _iv[:-1], _iv[1:], _iu, _iv, _iu, _iv])


def bruss_values(t, y):
    u, v = y[0::2], y[1::2]
    return np.concatenate([np.full(2 * NB, -2.0 * DB), np.full(4 * (NB - 1), DB),
                           2.0 * u * v - 4.0, u * u, 3.0 - 2.0 * u * v, -u * u])


def bruss_jac_sparse(t, y):
    return sparse.csc_matrix((bruss_values(t, y), (B_ROWS, B_COLS)), shape=(2 * NB, 2 * NB))


def bruss_jac_dense(t, y):
    J = np.zeros((2 * NB, 2 * NB))
    np.add.at(J, (B_ROWS, B_COLS), bruss_values(t, y))
    return J


def test_brusselator_jacobian_is_right():
    """The hand-written Jacobian against central differences (so the paths below compare like with like)."""
    y = YB + 0.1 * np.cos(np.arange(2 * NB))
    h = 1e-6
    Jfd = np.array([(bruss(0, y + h * e) - bruss(0, y - h * e)) / (2 * h) for e in np.eye(2 * NB)]).T
    assert np.max(np.abs(Jfd - bruss_jac_dense(0, y))) <= 1e-6 * np.max(np.abs(Jfd))
    np.testing.assert_array_equal(bruss_jac_sparse(0, y).toarray(), bruss_jac_dense(0, y))


@pytest.fixture(scope="module")
def bruss_ref():
    ref = solve_ivp(bruss, (0.0, TB), YB, method=DOP853, rtol=1e-13, atol=1e-13)
    assert ref.success
    return ref.y[:, -1]


JAC_PATHS = {
    "fd": {},
    "dense": {"jac": bruss_jac_dense},
    "sparse": {"jac": bruss_jac_sparse},
    "sparsity": {"jac_sparsity": sparse.csc_matrix((np.ones(len(B_ROWS)), (B_ROWS, B_COLS)),
                                                   shape=(2 * NB, 2 * NB))},
    "pattern": {"jac_pattern": (B_ROWS, B_COLS), "jac_values": bruss_values},
    "pattern_dense": {"jac_pattern": (B_ROWS, B_COLS), "jac_values": bruss_values, "linear_solver": "dense"},
    "pattern_sparse": {"jac_pattern": (B_ROWS, B_COLS), "jac_values": bruss_values, "linear_solver": "sparse"},
}


@pytest.fixture(scope="module")
def bruss_runs():
    out = {}
    for name, kw in JAC_PATHS.items():
        f = Counted(bruss)
        sol = solve_ivp(f, (0.0, TB), YB, method=BDF, rtol=BRUSS_RTOL, atol=BRUSS_RTOL, **kw)
        out[name] = (sol, f.calls)
    return out


@pytest.mark.parametrize("path", list(JAC_PATHS))
def test_jacobian_paths_against_reference(bruss_runs, bruss_ref, path):
    sol, calls = bruss_runs[path]
    assert sol.success, sol.message
    # scipy's BDF and this one: 3.0 rtol with any Jacobian option
    assert rel_max(sol.y[:, -1], bruss_ref) <= 20 * BRUSS_RTOL
    assert sol.nfev == calls
    if path == "fd":
        assert sol.njev >= 1


def test_analytic_jacobian_paths_agree_to_roundoff(bruss_runs):
    """dense, sparse and pattern (with its repeated entries summed, into a band, dense or sparse Newton
    matrix) are the same Jacobian: the same run."""
    sd = bruss_runs["dense"][0]
    for path in ("sparse", "pattern", "pattern_dense", "pattern_sparse"):
        s = bruss_runs[path][0]
        assert len(s.t) == len(sd.t), path
        assert s.njev == sd.njev and s.nlu == sd.nlu, path
        assert rel_max(s.y[:, -1], sd.y[:, -1]) <= 1e-10, path


def test_fd_jacobian_paths_agree_within_tolerance(bruss_runs):
    ya = bruss_runs["dense"][0].y[:, -1]
    for path in ("fd", "sparsity"):
        assert rel_max(bruss_runs[path][0].y[:, -1], ya) <= 5 * BRUSS_RTOL


def test_jacobian_cost(bruss_runs):
    """Analytic: no right-hand-side calls for the Jacobian; FD: n per Jacobian; grouped FD: a few."""
    n = 2 * NB
    sa, ca = bruss_runs["dense"]
    sf, cf = bruss_runs["fd"]
    sg, cg = bruss_runs["sparsity"]
    steps = len(sa.t) - 1
    assert sa.njev <= max(5, steps // 10)
    # the FD run's extra calls are (about) n per Jacobian; the analytic run avoids all of them
    assert cf - ca >= 0.8 * n * sf.njev, (cf, ca, sf.njev)
    assert ca <= 0.8 * cf
    # grouped differences: the band (3, 3) needs ~7 groups, far fewer than n
    assert cg - ca <= 15 * sg.njev, (cg, ca, sg.njev)


def test_constant_jacobian(chain_runs):
    """A constant Jacobian (ndarray or sparse) on the linear chain: exact, evaluated never or once."""
    for J in (AC, ACS):
        f = Counted(lambda t, y: AC @ y)
        sol = solve_ivp(f, (0.0, TC), YC, method=BDF, rtol=CHAIN_RTOL, atol=1e-3 * CHAIN_RTOL, jac=J)
        assert sol.success
        assert rel_max(sol.y[:, -1], YC_EXACT) <= 30 * CHAIN_RTOL
        assert sol.njev <= 1
        # same Jacobian as the pattern runs of the chain: the same steps
        assert len(sol.t) == len(chain_runs["dense"][0])
        assert rel_max(sol.y[:, -1], chain_runs["dense"][1][:, -1]) <= 1e-10


# 7 -------------------------------------------------------------------------------------------------------------
def test_dense_output_against_closed_form():
    rtol = 1e-6
    sol = solve_ivp(lin_fun, (0.0, T5), Y5, method=BDF, rtol=rtol, atol=1e-3 * rtol, jac=A5, dense_output=True)
    assert sol.success
    ts = np.linspace(0.0, T5, 2001)[1:-1]
    ts = ts[~np.isin(ts, sol.t)]
    exact = lin_exact(ts)
    scale = np.max(np.abs(exact))
    # scipy's BDF interpolant: 1.5 rtol
    assert np.max(np.abs(sol.sol(ts) - exact)) <= LIN_BOUND * rtol * scale
    # t_eval output: the same interpolant at those times
    te = np.linspace(0.0, T5, 37)
    sol2 = solve_ivp(lin_fun, (0.0, T5), Y5, method=BDF, rtol=rtol, atol=1e-3 * rtol, jac=A5, t_eval=te)
    np.testing.assert_array_equal(sol2.t, te)
    assert np.max(np.abs(sol2.y - lin_exact(te))) <= LIN_BOUND * rtol * scale
    assert np.max(np.abs(sol2.y - sol.sol(te))) <= 1e-12 * scale


def test_dense_output_at_step_ends_and_shapes():
    s = BDF(lin_fun, 0.0, Y5, T5, rtol=1e-6, atol=1e-9, jac=A5)
    nsteps = 0
    while s.status == "running":
        y_old = s.y.copy()
        s.step()
        nsteps += 1
        d = s.dense_output()
        assert d.t_old == s.t_old and d.t == s.t
        scale = np.max(np.abs(s.y)) + np.max(np.abs(y_old))
        assert np.max(np.abs(d(s.t) - s.y)) <= 1e-13 * scale
        assert np.max(np.abs(d(s.t_old) - y_old)) <= 1e-13 * scale
        assert d(0.5 * (s.t_old + s.t)).shape == (5,)
        assert d(np.linspace(s.t_old, s.t, 4)).shape == (5, 4)
    assert nsteps > 10


# 8 -------------------------------------------------------------------------------------------------------------
def test_terminal_event_with_direction():
    """y' = -y: y = 0.5 at t = ln 2 (direction -1, terminal); an up-crossing event never fires."""
    def down(t, y):
        return y[0] - 0.5
    down.terminal, down.direction = True, -1

    def up(t, y):
        return y[0] - 0.5
    up.direction = 1

    sol = solve_ivp(lambda t, y: -y, (0.0, 5.0), [1.0], method=BDF, rtol=1e-10, atol=1e-12, events=[down, up])
    assert sol.status == 1
    assert len(sol.t_events[0]) == 1 and len(sol.t_events[1]) == 0
    assert abs(sol.t_events[0][0] - np.log(2.0)) <= 1e-8
    assert sol.t[-1] == sol.t_events[0][0]
    assert abs(sol.y_events[0][0][0] - 0.5) <= 1e-9


def test_direction_filtered_crossings_of_damped_oscillation():
    """x = e^(-a t) cos(w t): zeros at (k + 1/2) pi / w; upward ones at k odd."""
    a, w = 0.3, 4.0

    def f(t, y):
        return np.array([y[1], -(a * a + w * w) * y[0] - 2.0 * a * y[1]])

    def zero_up(t, y):
        return y[0]
    zero_up.direction = 1

    sol = solve_ivp(f, (0.0, 6.0), [1.0, -a], method=BDF, rtol=1e-10, atol=1e-12, events=zero_up)
    assert sol.status == 0
    k = np.arange(0, 20)
    zeros = (k + 0.5) * np.pi / w
    expect = zeros[(k % 2 == 1) & (zeros < 6.0)]
    assert len(sol.t_events[0]) == len(expect) == 4
    np.testing.assert_allclose(sol.t_events[0], expect, rtol=0, atol=1e-8)


# 9 -------------------------------------------------------------------------------------------------------------
def test_backward_integration():
    """From t = 1 to 0: y1' = y1 (decays backwards) and y2' = 1000 (y2 - cos t) - sin t (stiff backwards)."""
    def f(t, y):
        return np.array([y[0], 1000.0 * (y[1] - np.cos(t)) - np.sin(t)])

    rtol = 1e-8
    sol = solve_ivp(f, (1.0, 0.0), [np.e, np.cos(1.0) + 0.1], method=BDF, rtol=rtol, atol=1e-12,
                    dense_output=True)
    assert sol.success, sol.message
    assert sol.t[0] == 1.0 and sol.t[-1] == 0.0
    assert np.all(np.diff(sol.t) < 0)

    def exact(t):
        return np.array([np.exp(t), np.cos(t) + 0.1 * np.exp(1000.0 * (t - 1.0))])

    assert rel_max(sol.y[:, -1], exact(0.0)) <= 10 * rtol
    ts = np.linspace(0.9, 0.0, 50)
    assert np.max(np.abs(sol.sol(ts) - exact(ts))) <= 10 * rtol * np.e
    # the stiff (backwards-decaying) component did not need tiny steps all the way
    assert len(sol.t) < 500


# 10 ------------------------------------------------------------------------------------------------------------
def test_max_step_respected():
    max_step = 0.01
    sol = solve_ivp(lin_fun, (0.0, 1.0), Y5, method=BDF, rtol=1e-3, atol=1e-6, jac=A5, max_step=max_step)
    assert sol.success
    assert np.all(np.diff(sol.t) <= max_step * (1 + 1e-12))
    assert len(sol.t) >= 101
    assert rel_max(sol.y[:, -1], lin_exact(1.0)) <= LIN_BOUND * 1e-3


def test_max_step_negative_direction():
    sol = solve_ivp(lambda t, y: -y, (1.0, 0.0), [1.0], method=BDF, max_step=0.05)
    assert sol.success
    assert np.all(-np.diff(sol.t) <= 0.05 * (1 + 1e-12))


def test_first_step_is_used():
    for h0 in (1e-5, 1e-4):         # both accepted at once (local error h0^2 / 2 << rtol)
        sol = solve_ivp(lambda t, y: -y, (0.0, 1.0), [1.0], method=BDF, first_step=h0, rtol=1e-6, atol=1e-9)
        assert sol.success
        assert sol.t[1] - sol.t[0] == pytest.approx(h0, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1e-3, 2.0])
def test_first_step_validated(bad):
    with pytest.raises(ValueError):
        solve_ivp(lambda t, y: -y, (0.0, 1.0), [1.0], method=BDF, first_step=bad)


def test_array_atol():
    """A slow O(1) decay and a 1e-8-amplitude oscillation: only a per-component atol resolves the latter."""
    w = 5.0

    def f(t, y):
        return np.array([-y[0], w * y[2], -w * y[1]])

    y0 = np.array([1.0, 1e-8, 0.0])
    t_end = 3.0
    exact = np.array([np.exp(-t_end), 1e-8 * np.cos(w * t_end), -1e-8 * np.sin(w * t_end)])
    rtol = 1e-6

    def err_small(atol):
        sol = solve_ivp(f, (0.0, t_end), y0, method=BDF, rtol=rtol, atol=atol)
        assert sol.success
        return np.max(np.abs(sol.y[1:, -1] - exact[1:])) / 1e-8, abs(sol.y[0, -1] - exact[0]) / exact[0]

    e_arr, e0_arr = err_small(np.array([1e-9, 1e-16, 1e-16]))
    e_sca, _ = err_small(1e-9)
    # 2.4 periods of oscillation: the phase error accumulates; scipy's BDF gives 29 rtol (scalar atol: 1e5 rtol)
    assert e_arr <= 100 * rtol
    assert e0_arr <= 10 * rtol
    assert e_sca > 100 * e_arr         # the scalar atol really leaves the small component uncontrolled


def test_atol_shape_checked():
    with pytest.raises(ValueError):
        solve_ivp(lin_fun, (0.0, 1.0), Y5, method=BDF, atol=[1e-6, 1e-6])


def test_complex_y0_rejected():
    with pytest.raises(ValueError):
        solve_ivp(lambda t, y: -y, (0.0, 1.0), np.array([1.0 + 1.0j]), method=BDF)


def test_finite_time_blowup_fails_cleanly(hang_guard):
    """y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1; the run must stop with a failure, not hang."""
    with hang_guard(120):
        sol = solve_ivp(lambda t, y: y * y, (0.0, 2.0), [1.0], method=BDF)
    assert sol.status == -1
    assert not sol.success
    assert isinstance(sol.message, str) and sol.message
    assert 0.9 < sol.t[-1] < 1.0
    # up to where it went, it followed the solution
    assert sol.y[0, -1] > 100


# 11 ------------------------------------------------------------------------------------------------------------
def chain_model(n=4, d=10.0):
    """Torque source -> j1 -> sd1 -> ... -> jn -> sdn -> ground (as benchmarks/chain.py, more damping: the
    natural modes at ~1000 rad/s are damped with zeta = 0.5, so the global error stays proportional to rtol)."""
    m = ac.Model(f"bdf_chain{n}")
    src = m.add(Torque("src", tau=10.0 * ac.sin(2 * ac.pi * 5.0 * ac.t)))
    js = [m.add(Inertia(f"j{k}", J=0.01)) for k in range(1, n + 1)]
    sds = [m.add(SpringDamper(f"sd{k}", c=1e4, d=d)) for k in range(1, n + 1)]
    ground = m.add(Fixed("ground"))
    m.connect(src.flange, js[0].flange_a)
    for k in range(n):
        m.connect(js[k].flange_b, sds[k].flange_a)
        m.connect(sds[k].flange_b, js[k + 1].flange_a if k + 1 < n else ground.flange)
    return m


@pytest.fixture(scope="module")
def compiled_chain():
    return ac.compile_model(chain_model())


@pytest.fixture(scope="module")
def chain_reference(compiled_chain):
    res = ac.simulate(compiled_chain, 0.5, method="DOP853", rtol=1e-12, atol=1e-14, n_points=101)
    assert res.success
    return res


@pytest.fixture
def bdf_steps(monkeypatch):
    """Counts the steps taken by acausal.simulate.bdf.BDF (whoever constructs it)."""
    steps = [0]
    orig = BDF._step_impl

    def counting(self):
        steps[0] += 1
        return orig(self)

    monkeypatch.setattr(BDF, "_step_impl", counting)
    return steps


@pytest.mark.parametrize("jit", ["0", "1"])
def test_simulate_with_bdf_against_dop853(compiled_chain, chain_reference, bdf_steps, monkeypatch, jit):
    """method="BDF" on the Python BDF (ACAUSAL_JIT=0) and on its compiled segments (the default where they
    apply, acausal.simulate.jit): both against DOP853."""
    from acausal.simulate.jit import numba_available
    if jit == "1" and not numba_available():
        pytest.skip("numba is not installed")
    monkeypatch.setenv("ACAUSAL_JIT", jit)
    rtol = 1e-8
    res = ac.simulate(compiled_chain, 0.5, method="BDF", rtol=rtol, atol=1e-3 * rtol, n_points=101)
    assert res.success, res.message
    if jit == "0":
        assert bdf_steps[0] > 0, "method='BDF' did not run acausal.simulate.bdf.BDF"
    else:
        assert bdf_steps[0] == 0 and res.stats["segments_compiled"] > 0
        assert res.stats["nlu"] > 0
    assert res.stats["njev"] > 0
    assert len(compiled_chain.state_names) == 8
    for n in compiled_chain.state_names:
        ref = chain_reference[n]
        # scipy's BDF: 27 rtol
        assert np.max(np.abs(res[n] - ref)) <= 100 * rtol * np.max(np.abs(ref)), n


def test_simulate_with_scipy_bdf_class(compiled_chain, chain_reference, bdf_steps):
    rtol = 1e-8
    res = ac.simulate(compiled_chain, 0.5, method=scipy.integrate.BDF, rtol=rtol, atol=1e-3 * rtol, n_points=101)
    assert res.success, res.message
    assert bdf_steps[0] == 0          # scipy's own solver ran
    for n in compiled_chain.state_names:
        ref = chain_reference[n]
        assert np.max(np.abs(res[n] - ref)) <= 100 * rtol * np.max(np.abs(ref)), n


# ---------------------------------------------------------------------------------------------------------------
# Stiff hydraulic models of the library: behaviour like scipy's BDF where scipy's works, and no false Newton
# divergence where the corrections fall below the round-off of the states (there scipy's BDF stops).
# ---------------------------------------------------------------------------------------------------------------

def _model_run(name):
    import importlib
    from acausal.cli import simulate_kwargs
    mod = importlib.import_module(f"acausal.models.{name}")
    cm = ac.compile_model(mod.model())
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    run.pop("method", None)                       # the tests choose the method
    return cm, t_end, run


def test_clutch_hydraulics_takes_the_steps_scipys_bdf_takes():
    cm, t_end, run = _model_run("clutch_hydraulics")
    ours = ac.simulate(cm, t_end, method="BDF", **run)
    theirs = ac.simulate(cm, t_end, method=scipy.integrate.BDF, **run)
    ref = ac.simulate(cm, t_end, method="Radau", **{**run, "rtol": 1e-8})
    assert abs(ours.stats["nsteps"] - theirs.stats["nsteps"]) <= 0.1 * theirs.stats["nsteps"]
    scale = np.max(np.abs(ref.x), axis=0) + 1e-12
    assert np.max(np.abs(ours.x[-1] - ref.x[-1]) / scale) < 1e-5


def test_synchroniser_actuation_resting_at_a_stop_does_not_stall_bdf():
    """The shift piston rests against its stop for 0.1 s: Newton corrections of ~1e-19 (scaled) do not change
    the states at all, which a contraction-rate test alone reads as divergence."""
    cm, t_end, run = _model_run("synchroniser_actuation")
    ours = ac.simulate(cm, t_end, method="BDF", **run)
    ref = ac.simulate(cm, t_end, method="Radau", **{**run, "rtol": 1e-9})
    assert [(e.component, e.to_mode) for e in ours.events] == [(e.component, e.to_mode) for e in ref.events]
    scale = np.max(np.abs(ref.x), axis=0) + 1e-12
    assert np.max(np.abs(ours.x[-1] - ref.x[-1]) / scale) < 1e-5


# ---------------------------------------------------------------------------------------------------------------
# Edge cases found in review
# ---------------------------------------------------------------------------------------------------------------

def test_nan_at_the_start_is_an_error_not_a_hang(hang_guard):
    with hang_guard(120), pytest.raises(ValueError, match="not finite at t0"):
        solve_ivp(lambda t, y: [np.nan, -y[1]], (0, 1), [1.0, 1.0], method=BDF)


def test_max_step_limited_runs_reuse_the_factorisation():
    lam = np.array([1.0, 10.0, 1e4])
    sol = solve_ivp(lambda t, y: -lam * (y - np.cos(t)), (0, 1), [1.0, 1.0, 1.0], method=BDF,
                    jac=lambda t, y: np.diag(-lam), rtol=1e-6, atol=1e-9, max_step=1e-3)
    assert sol.success and len(sol.t) - 1 >= 1000
    assert sol.nlu < 0.1 * (len(sol.t) - 1)          # not one factorisation per step (round-off of t)
    exact_fast = np.cos(1.0)                          # the stiff components sit on cos(t) (up to O(1/lam))
    assert abs(sol.y[2, -1] - exact_fast) < 1e-3


def test_constant_jacobian_is_not_reevaluated_after_newton_failures():
    mu = 50.0
    f = lambda t, y: [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]]
    J = np.array([[0.0, 1.0], [-1.0, mu]])            # a poor but constant Jacobian
    ours = solve_ivp(f, (0, 15), [2.0, 0.0], method=BDF, jac=J, rtol=1e-6)
    theirs = solve_ivp(f, (0, 15), [2.0, 0.0], method=ScipyBDF, jac=J, rtol=1e-6)
    assert ours.success and ours.njev == 0
    assert ours.nlu <= 1.05 * theirs.nlu + 5


def test_vectorized_fun():
    f = lambda t, y: np.vstack([-y[0], -10 * y[1]])     # takes (n, k), returns (n, k)
    sol = solve_ivp(f, (0, 1), [1.0, 1.0], method=BDF, vectorized=True, rtol=1e-8, atol=1e-10)
    assert sol.success and np.allclose(sol.y[:, -1], [np.exp(-1), np.exp(-10)], rtol=1e-6)


def test_bad_jacobian_patterns_and_values_are_clear_errors():
    f = lambda t, y: -y
    with pytest.raises(ValueError, match="indices must lie"):
        solve_ivp(f, (0, 1), np.ones(3), method=BDF, jac_pattern=([0, 1, 5], [0, 1, 2]),
                  jac_values=lambda t, y: -np.ones(3))
    with pytest.raises(ValueError, match="equal length"):
        solve_ivp(f, (0, 1), np.ones(3), method=BDF, jac_pattern=([0, 1], [0, 1, 2]),
                  jac_values=lambda t, y: -np.ones(3))
    with pytest.raises(ValueError, match="returned 1 values"):
        solve_ivp(f, (0, 1), np.ones(3), method=BDF, jac_pattern=([0, 1, 2], [0, 1, 2]),
                  jac_values=lambda t, y: -np.ones(1))


@pytest.mark.parametrize("kind", ["values", "callable"])
def test_a_jacobian_that_is_not_finite_once_falls_back_to_differences(kind):
    mu = 100.0
    f = lambda t, y: [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]]
    calls = {"n": 0}

    def dense(t, y):
        calls["n"] += 1
        if calls["n"] == 3:
            return np.full((2, 2), np.nan)
        return np.array([[0.0, 1.0], [-2 * mu * y[0] * y[1] - 1.0, mu * (1 - y[0] ** 2)]])

    if kind == "values":
        opts = dict(jac_pattern=([0, 0, 1, 1], [0, 1, 0, 1]), jac_values=lambda t, y: dense(t, y).ravel())
    else:
        opts = dict(jac=dense)
    sol = solve_ivp(f, (0, 200), [2.0, 0.0], method=BDF, rtol=1e-6, **opts)
    ref = solve_ivp(f, (0, 200), [2.0, 0.0], method="Radau", rtol=1e-10, atol=1e-10)
    assert sol.success and calls["n"] > 3
    assert abs(sol.y[0, -1] - ref.y[0, -1]) < 1e-2 * max(1.0, abs(ref.y[0, -1]))
