"""A nonlinear algebraic loop whose residual has no symbolic derivative (sign) is solved by Newton's method on
forward differences, as docs/solvers.md says (it used to raise a bare NotImplementedError in codegen).

The loop: a damper whose torque is given implicitly by tau + sign(tau)*tau**2 = k*w, on an inertia J with
J*dw/dt = -tau. For w > 0 the torque is the positive root tau = (sqrt(1 + 4 k w) - 1)/2, which gives an
independent reference ODE integrated by scipy."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import acausal as ac
from acausal import Eq, Variable, der
from acausal.library.rotational import Inertia

K, J, W0 = 2.0, 1.0, 3.0


class ImplicitDamper(ac.Component):
    """Torque tau (N*m) with tau + sign(tau)*tau**2 = k*w (k = 2 N*m*s/rad): a test element only."""

    flange = ac.RotationalFlange(doc="Flange")
    w = Variable(unit="rad/s", doc="Speed of the flange")
    tau = Variable(unit="N*m", doc="Torque taken from the flange")

    def equations(self):
        return [Eq(self.w, der(self.flange.phi)), Eq(self.flange.tau, self.tau),
                Eq(self.tau + ac.sign(self.tau) * self.tau ** 2, K * self.w)]


def _model():
    m = ac.Model("implicit_damper")
    j = m.add(Inertia("j", J=J))
    d = m.add(ImplicitDamper("dmp"))
    m.connect(j.flange_b, d.flange)
    return m


@pytest.mark.parametrize("method", ["RK45", "BDF"])
def test_loop_with_sign_in_the_residual_is_solved(method):
    cm = ac.compile_model(_model())
    grid = np.linspace(0.0, 1.0, 101)
    res = ac.simulate(cm, 1.0, x0={"j.w": W0}, t_eval=grid, method=method, rtol=1e-10, atol=1e-12)
    # the loop is iterated in the compiled kernels, on forward differences (it has no compiled Jacobian)
    assert cm.numeric.stages[0].jacobian is None and res.stats["segments_compiled"] > 0
    assert res.stats["segments_python"] == 0
    tau, w = res["dmp.tau"], res["j.w"]
    assert np.max(np.abs(tau + np.sign(tau) * tau ** 2 - K * w)) <= 1e-10 * K * W0     # the loop is solved
    ref = solve_ivp(lambda t, y: [-(np.sqrt(1 + 4 * K * y[0]) - 1) / 2 / J], (0.0, 1.0), [W0], t_eval=grid,
                    rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(w - ref.y[0])) <= 1e-7 * W0
    assert w[-1] == pytest.approx(ref.y[0, -1], rel=1e-7) and 0 < w[-1] < W0


def test_loop_with_sign_survives_the_compile_cache():
    """The finite-difference Jacobian is part of the compiled model, which is pickled into the cache."""
    first = ac.compile_model(_model())
    again = ac.compile_model(_model())
    assert again.from_cache
    a = ac.simulate(first, 0.5, x0={"j.w": W0}, n_points=11)
    b = ac.simulate(again, 0.5, x0={"j.w": W0}, n_points=11)
    assert np.array_equal(a["j.w"], b["j.w"])


def test_singular_linear_loop_in_a_batch_evaluation_is_a_simulation_error():
    """LinearStage.run_batch (re-initialisation and result evaluation at many points) reports a singular
    system as SimulationError with the loop's unknowns, as LinearStage.run does, not numpy's LinAlgError
    (found by the generated topologies: two friction elements stuck on one rigid body at t = 0)."""
    from acausal.compiler.stages import LinearStage
    # slot 2 (unknown z) solves a * z = b with a = W[1]: singular where W[1] == 0
    stage = LinearStage(np.array([2]), lambda Wt: np.column_stack([Wt[:, 1], np.ones(len(Wt))]), ("g.s_a",),
                        ("g: Brake.equations[9]",))
    Wm = np.array([[0.0, 0.5], [2.0, 4.0], [0.0, 0.0]])             # rows: t, a, z; two points
    stage.run_batch(Wm)
    assert Wm[2].tolist() == [0.5, 0.25]
    Wm = np.array([[0.0, 0.5], [2.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ac.SimulationError, match=r"g\.s_a at t = 0\.5 s") as exc:
        stage.run_batch(Wm)
    assert "Brake.equations[9]" in exc.value.hint


class NoRealRoot(ImplicitDamper):
    """A test element whose loop tau**2 + c = k*w has no real solution once k*w < c (c = 1 N**2*m**2)."""

    def equations(self):
        return [Eq(self.w, der(self.flange.phi)), Eq(self.flange.tau, self.tau),
                Eq(self.tau ** 2 + ac.sign(self.tau) * 1e-3 * self.tau + 1.0, K * self.w)]


def test_a_loop_the_kernel_cannot_solve_goes_to_the_python_stage_and_its_error(monkeypatch):
    """Where the kernel's Newton iteration fails (no real root as the speed falls), the segment is handed to
    the Python stage, which reports the loop by name: the same SimulationError as without the kernels."""
    from acausal.simulate.jit import JitSegments
    m = ac.Model("no_real_root")
    j = m.add(Inertia("j", J=J))
    d = m.add(NoRealRoot("dmp"))
    m.connect(j.flange_b, d.flange)
    cm = ac.compile_model(m)
    handed, kernel_results = [], []
    python_path, kernel = JitSegments._python, JitSegments._kernel
    monkeypatch.setattr(JitSegments, "_python", lambda self, *a: handed.append(a[1]) or python_path(self, *a))
    monkeypatch.setattr(JitSegments, "_kernel", lambda self, *a, **k: kernel_results.append(
        kernel(self, *a, **k)) or kernel_results[-1])
    errors = []
    for jit in ("1", "0"):
        monkeypatch.setenv("ACAUSAL_JIT", jit)
        with pytest.raises(ac.SimulationError, match=r"Newton iteration did not converge for dmp\.tau") as exc:
            ac.simulate(cm, 5.0, x0={"j.w": W0}, rtol=1e-8)
        errors.append((str(exc.value), exc.value.t))
        if jit == "1":       # the kernel ran the segment, failed inside it and handed the segment to Python
            assert kernel_results == [None] and handed == [(0.0, 5.0)]
    assert errors[0] == errors[1] and errors[0][1] > 0
