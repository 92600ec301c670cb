"""The Python-float paths of the event loop and the initial-value solve against the numpy forms they replace
for the few values a hybrid model has: the same results (bit for bit where the operations are the same), and
the Gauss-Newton solve of an initial value linear in the states in one step."""

import math

import numpy as np
import pytest

from acausal.simulate import initial as initial_mod
from acausal.simulate.events import HybridRunner, _abs_max_1


# -- the small square solve --------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_square_solve_agrees_with_lapack(n):
    """Regular systems: the elimination's step agrees with LAPACK's solve to round-off of the condition."""
    rng = np.random.default_rng(n)
    for _ in range(300):
        J = rng.normal(size=(n, n)) * 10.0 ** rng.integers(-3, 4)
        if rng.random() < 0.3:
            J[rng.integers(n), rng.integers(n)] = 0.0
        r = rng.normal(size=n) * 10.0 ** rng.integers(-6, 3)
        cond = np.linalg.cond(J)
        got = initial_mod._square_solve(J, r)
        if got is None:            # refused only where a pivot is tiny against the largest entry
            assert cond > 1e6
            continue
        want = np.linalg.solve(J, -r)
        assert np.allclose(got, want, rtol=0, atol=1e-13 * cond * (1 + np.abs(want).max()))
        assert np.allclose(J @ got, -r, rtol=0, atol=1e-12 * cond * np.abs(J).max() * (1 + np.abs(got).max()))


def test_square_solve_refuses_singular_and_non_finite():
    """A singular, nearly singular, all-zero or non-finite system goes to the least-squares solve (None)."""
    sq = initial_mod._square_solve
    assert sq(np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([1.0, 1.0])) is None
    assert sq(np.array([[1.0, 0.0], [0.0, 1e-12]]), np.array([1.0, 1.0])) is None
    assert sq(np.zeros((3, 3)), np.ones(3)) is None
    assert sq(np.array([[1.0, np.nan], [0.0, 1.0]]), np.ones(2)) is None
    assert sq(np.eye(2), np.array([np.inf, 1.0])) is None
    assert sq(np.eye(2), np.array([1.0, np.nan])) is None


def test_square_solve_keeps_exact_zeros():
    """A triangular system with coefficients of one (absolute speeds from relative ones) is solved exactly;
    LAPACK's least-squares solve leaves round-off where the answer is 0, which the initial-value solve then
    took a further evaluation to put back."""
    J = np.array([[-1.0, -1.0], [0.0, -1.0]])
    r = np.array([100.0, -0.0])
    got = initial_mod._square_solve(J, r)
    assert got.tolist() == [100.0, 0.0]
    assert np.linalg.lstsq(J, -r, rcond=None)[0][1] != 0.0       # what the old path gave (round-off)


def test_gauss_newton_solves_a_linear_map_in_one_step():
    """Forward differences with power-of-two steps are exact for residuals linear in the states with
    coefficients of one: the second evaluation already meets the tolerance, and the answer is exact."""
    calls = []
    goal = np.array([100.0, 0.0])

    def g(X):                                       # j1.w = w_rel + w_load, j2.w = w_load
        calls.append(X.shape[1])
        w_rel, w_load = X
        return np.array([w_rel + w_load, w_load]) - goal[:, None]
    x = initial_mod.gauss_newton(g, np.array([0.0, 0.0]), goal, max_iter=30, tol=1e-12, weights=np.ones(2),
                                 step_tol=1e-14)
    assert x.tolist() == [100.0, 0.0]
    assert calls == [3, 3]


def test_gauss_newton_still_converges_on_a_nonlinear_map():
    """The rounded steps change nothing about convergence on a nonlinear residual (a circle and a line)."""
    goal = np.array([2.0, 0.5])

    def g(X):
        a, b = X
        return np.array([a * a + b * b, a - b]) - goal[:, None]
    x = initial_mod.gauss_newton(g, np.array([1.0, 0.1]), goal, max_iter=30, tol=1e-12, step_tol=1e-14)
    a, b = x
    assert a * a + b * b == pytest.approx(2.0, rel=1e-12) and a - b == pytest.approx(0.5, rel=1e-12)
    b_exact = (-0.5 + math.sqrt(0.25 - 2 * (0.25 - 2.0))) / 2
    assert b == pytest.approx(b_exact, rel=1e-12)


# -- the event loop's Python-float reductions ---------------------------------------------------------------

def _specials(rng, n):
    a = rng.normal(size=n) * 10.0 ** rng.integers(-3, 14, size=n)
    if n and rng.random() < 0.5:
        a[rng.integers(n)] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0])
    if n > 1 and rng.random() < 0.2:
        a[rng.integers(n)] = np.nan
    return a


@pytest.mark.parametrize("n", [1, 2, 5, 32, 33, 80])
def test_abs_max_1_is_numpys(n):
    rng = np.random.default_rng(n)
    for _ in range(300):
        a = _specials(rng, n)
        want = max(1.0, float(np.max(np.abs(a))))
        got = _abs_max_1(a)
        assert got == want or (math.isnan(got) and math.isnan(want))


@pytest.mark.parametrize("n", [1, 2, 5, 32, 33, 80])
def test_bounded_is_numpys(n):
    rng = np.random.default_rng(100 + n)

    class Runner:                                   # the two attributes `_bounded` reads
        pass
    for _ in range(300):
        runner = Runner()
        runner.scale = np.abs(rng.normal(size=n)) * 10.0 ** rng.integers(-3, 3) + 1e-3
        runner._scale_list = None
        x = _specials(rng, n)
        want = bool((np.abs(x) / runner.scale).max() <= 1e12)
        assert HybridRunner._bounded(runner, x) == want


# -- components that decide only their start mode ------------------------------------------------------------

def _library_components():
    import importlib
    import pkgutil

    import acausal.library as lib
    from acausal import Component
    seen = {}
    for info in pkgutil.walk_packages(lib.__path__, lib.__name__ + "."):
        mod = importlib.import_module(info.name)
        for obj in vars(mod).values():
            if isinstance(obj, type) and issubclass(obj, Component) and obj.__module__ == mod.__name__:
                seen[obj.__qualname__] = obj
    return seen


def test_start_only_declarations_hold():
    """A component class that declares `decides_at_start_only` returns None from decide() after the start, in
    every mode and for probe values on both sides of every threshold (the event loop does not ask it then);
    the OnOff valve is the library's one such class."""
    from acausal.library.actuators import OnOffSolenoidValve
    from acausal.library.hydraulic import Fluid
    from acausal.simulate.modes import ModeValues
    declared = sorted(n for n, c in _library_components().items() if c.__dict__.get("decides_at_start_only"))
    assert declared == ["OnOffSolenoidValve"]
    valve = OnOffSolenoidValve("v", fluid=Fluid(rho=850.0, beta=1.0e9, mu=0.017), A_max=1e-6, Cd=0.6,
                               t_on=4e-3, t_off=6e-3, T_v=1.5e-3, u=0.0)
    for mode in ("off", "switching_on", "on", "switching_off"):
        for u in (-1.0, 0.0, 0.4999, 0.5, 0.5001, 1.0, 2.0):
            v = ModeValues(u=u)
            v.guards, v.fired = [0.0] * 6, None
            assert valve.decide(mode, v, False) is None
            for j in range(6):
                v.fired = j
                assert valve.decide(mode, v, False) is None
    assert valve.decide("off", ModeValues(u=1.0), True) == "on"


def test_start_only_decisions_are_the_full_decisions():
    """For a start-only component the event loop's decision without building the probe values is the one
    with them: every mode, random guard values (either sign, exact zeros), each guard fired or none."""
    from acausal.simulate import modes
    import acausal as ac
    from acausal.models import synchroniser_actuation as sa
    cm = ac.compile_model(sa.model())
    names = list(cm.numeric.discrete_names)
    rng = np.random.default_rng(7)
    specs = [h for h in cm.runtime.hybrid if modes._start_only(h)]
    assert specs
    for h in specs:
        k = names.index(h.mode_var)
        n_vals = len(h.guards) + len(h.probes)
        for m in range(len(h.labels)):
            for _ in range(40):
                vals = rng.choice([-1.0, 0.0, 1.0, 1e-300, -1e-300], size=n_vals) * rng.random(n_vals)
                d = np.zeros(len(names))
                d[k] = m
                for fired in [None] + list(range(len(h.guards))):
                    fast_d, slow_d = d.copy(), d.copy()
                    fast = modes.decide(h, 0.1, vals, d, fast_d, False, names, fired, k=k)
                    h.__dict__["_start_only"] = False
                    try:
                        slow = modes.decide(h, 0.1, vals, d, slow_d, False, names, fired, k=k)
                    finally:
                        h.__dict__["_start_only"] = True
                    assert [(str(e), r) for e, r in fast] == [(str(e), r) for e, r in slow]
                    assert np.array_equal(fast_d, slow_d)


def test_start_only_is_not_inherited_by_a_decide_override():
    """A subclass of a start-only class that overrides decide() without declaring the flag again is asked at
    every event; one that declares it again, or only inherits decide(), is not."""
    from acausal import Component
    from acausal.library.actuators import OnOffSolenoidValve
    from acausal.library.rotational import Clutch, Inertia
    from acausal.simulate.modes import start_only_class

    class Acts(OnOffSolenoidValve):
        def decide(self, mode, values, initial):
            return "off"

    class Declares(Acts):
        decides_at_start_only = True

        def decide(self, mode, values, initial):
            return None if not initial else "off"

    class Inherits(OnOffSolenoidValve):
        pass
    assert start_only_class(OnOffSolenoidValve) and start_only_class(Inherits) and start_only_class(Declares)
    assert not start_only_class(Acts)
    assert not start_only_class(Clutch)
    assert start_only_class(Inertia) and start_only_class(Component)


# -- the probe of a guard's dependence on the states ---------------------------------------------------------

def test_moved_by_states_leaves_the_work_vector_as_it_was():
    """`HybridRunner._moved_by_states` evaluates at perturbed states; the evaluator's work vector (a Newton
    block's start for the next evaluation) is what it was before."""
    class Ev:
        def __init__(self):
            self.W = np.array([0.0, 0.5, 1.0, 2.0, 7.0])

        def full(self, t, x):
            self.W[2:4] = x
            self.W[4] = -1.0                     # a Newton block's solution written into W
            return np.array([x[0] - x[1]])

    class Runner:
        pass
    runner = Runner()
    runner.n, runner.scale, runner.ev = 2, np.ones(2), Ev()
    before = runner.ev.W.copy()
    assert HybridRunner._moved_by_states(runner, 0.0, np.array([1.0, 2.0]), 0, -1.0)
    assert np.array_equal(runner.ev.W, before)


# -- rank-deficient Newton loops ------------------------------------------------------------------------------

def test_minimum_norm_steps_keep_the_newton_solution_where_the_residual_is_not_a_number():
    """A rank-deficient loop (its second row twice the first) with a kink, whose Newton solution (2, -1)
    solves while its minimum-norm projection (0.5, 0.5) lands across the kink; the minimum-norm step from
    there goes where the residual is NaN (a square root of a negative number). The block keeps the Newton
    solution (it raised LinAlgError from the SVD of a NaN Jacobian)."""
    from acausal.compiler.stages import NewtonStage

    def residual(W):
        z0, z1 = W[0], W[1]
        with np.errstate(invalid="ignore"):
            r1 = z0 + z1 - 1.0 + max(0.0, z1 - z0 + 0.1) + 0.0 * np.sqrt(z0 - 0.01)
        return np.array([r1, 2.0 * r1])
    stage = NewtonStage(slots=np.array([0, 1]), residual=residual, jacobian=None, names=("a", "b"),
                        origins=("demo",))
    W = np.array([2.0, -1.0])
    stage.run(W)
    assert W.tolist() == [2.0, -1.0] and residual(W).tolist() == [0.0, 0.0]
