"""Every typed error of acausal/errors.py, raised for the modelling mistake it names, with a message that
says what and where (dotted names, origins) and, where DESIGN.md section 5 asks for it, a hint."""

import math

import numpy as np
import pytest
import sympy

import acausal as ac
from acausal import Component, Eq, RotationalFlange, TranslationalFlange, Variable, der
from acausal.errors import (ChatteringError, ConnectError, ModelError, ParameterError, SimulationError,
                            StructurallySingularError, UnbalancedModelError)
from acausal.library.blocks import Constant
from acausal.library.rotational import Damper, Fixed, IdealGear, Inertia, Spring, SpringDamper, Torque


def compile_(m, **kw):
    return ac.compile_model(m, cache=False, **kw)


# -- the hierarchy --------------------------------------------------------------------------------------------
def test_error_hierarchy_is_rooted_in_builtins():
    for cls in (ConnectError, ParameterError, UnbalancedModelError, StructurallySingularError):
        assert issubclass(cls, ModelError)
    assert issubclass(ModelError, ValueError)
    assert issubclass(ChatteringError, SimulationError) and issubclass(SimulationError, RuntimeError)
    e = ModelError("what went wrong", hint="do this", problems=["a.b", "c.d"])
    assert e.hint == "do this" and e.problems == ["a.b", "c.d"]
    assert str(e).splitlines() == ["what went wrong", "  a.b", "  c.d", "  Hint: do this"]
    s = SimulationError("failed", hint="try BDF", t=0.25)
    assert s.t == 0.25 and "Hint: try BDF" in str(s)


# -- unconnected inputs, missing and extra equations ---------------------------------------------------------
def test_unconnected_torque_input_is_a_flatten_model_error():
    m = ac.Model("loose_input")
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(src.flange, j.flange_a)
    with pytest.raises(ModelError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "src.tau" in msg and "Torque 'src'" in msg and "loose_input" in msg
    assert ei.value.hint and "inputs=" in ei.value.hint and "src.tau" in ei.value.hint


class MissingEquation(Component):
    """A flange-carrying component that forgets the equation for its cut torque."""

    flange = RotationalFlange(doc="Flange")
    x = Variable(unit="rad", doc="Copy of the flange angle")

    def equations(self):
        return [*super().equations(), Eq(self.x, self.flange.phi)]


def test_component_missing_an_equation_is_unbalanced():
    m = ac.Model("missing_eq")
    bad = m.add(MissingEquation("bad"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(bad.flange, j.flange_a)
    with pytest.raises(UnbalancedModelError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "missing_eq" in msg and "1 missing" in msg
    assert "bad.flange.tau" in msg                 # the culprit unknown is in the under-determined part
    assert "Free ends" in msg and "j.flange_b" in msg
    assert ei.value.hint and "unconnected" in ei.value.hint


class ExtraEquation(Component):
    """Fixes the angle and also (wrongly) the torque of its flange."""

    flange = RotationalFlange(doc="Flange")

    def equations(self):
        return [*super().equations(), Eq(self.flange.phi, 0), Eq(self.flange.tau, 0)]


def test_component_with_an_extra_equation_is_unbalanced():
    m = ac.Model("extra_eq")
    over = m.add(ExtraEquation("over"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(over.flange, j.flange_a)
    with pytest.raises(UnbalancedModelError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "too many" in msg and "extra_eq" in msg
    assert "over: ExtraEquation.equations[" in msg          # the origin of the competing equation
    assert ei.value.hint and "fixed twice" in ei.value.hint


def test_two_fixed_on_one_inertia_is_structurally_singular_naming_both():
    m = ac.Model("double_fixed")
    j = m.add(Inertia("j", J=1.0))
    fa, fb = m.add(Fixed("fa")), m.add(Fixed("fb"))
    m.connect(fa.flange, j.flange_a)
    m.connect(fb.flange, j.flange_b)
    with pytest.raises(StructurallySingularError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "double_fixed" in msg
    assert "fa: Fixed.equations[0]" in msg and "fb: Fixed.equations[0]" in msg
    assert ei.value.hint


def test_free_floating_spring_is_reported_with_its_name():
    m = ac.Model("floating")
    j = m.add(Inertia("j", J=1.0))
    f = m.add(Fixed("f"))
    m.connect(f.flange, j.flange_a)
    m.add(Spring("loose", c=10.0))                 # added, never connected
    with pytest.raises(ModelError) as ei:
        compile_(m)
    assert isinstance(ei.value, (StructurallySingularError, UnbalancedModelError))
    msg = str(ei.value)
    assert "loose.flange_a" in msg and "loose.flange_b" in msg
    assert ei.value.hint


class Contradiction(Component):
    """Two equations for x, none for y: the counts balance, the structure does not."""

    x = Variable(unit="1", doc="Determined twice")
    y = Variable(unit="1", doc="Determined by nothing")

    def equations(self):
        return [*super().equations(), Eq(self.x + der(self.x), 1), Eq(2 * self.x, 3)]


def test_structurally_singular_component_names_variable_and_equation():
    m = ac.Model("singular")
    m.add(Contradiction("cx"))
    with pytest.raises(StructurallySingularError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "cx.y" in msg and "cx: Contradiction.equations[" in msg
    assert ei.value.hint


def test_undeclared_symbol_in_equations():
    class UsesUndeclared(Component):
        x = Variable(unit="1", doc="x")

        def equations(self):
            return [Eq(self.x, sympy.Symbol("zz", real=True))]

    m = ac.Model("undeclared")
    m.add(UsesUndeclared("u"))
    with pytest.raises(ModelError) as ei:
        compile_(m)
    assert "zz" in str(ei.value) and "'u'" in str(ei.value)
    assert ei.value.hint and "declare" in ei.value.hint


# -- signal problems ------------------------------------------------------------------------------------------
def test_two_outputs_driving_one_input():
    m = ac.Model("two_drivers")
    k1, k2 = m.add(Constant("k1", k=1.0)), m.add(Constant("k2", k=2.0))
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(k1.y, src.tau)
    m.connect(k2.y, src.tau)
    m.connect(src.flange, j.flange_a)
    with pytest.raises(ModelError) as ei:
        compile_(m)
    msg = str(ei.value)
    assert "2 outputs drive" in msg and "k1.y" in msg and "k2.y" in msg and "connect(" in msg


def test_two_outputs_driving_one_input_is_not_also_called_unconnected():
    m = ac.Model("two_drivers_msg")
    k1, k2 = m.add(Constant("k1", k=1.0)), m.add(Constant("k2", k=2.0))
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(k1.y, src.tau)
    m.connect(k2.y, src.tau)
    m.connect(src.flange, j.flange_a)
    with pytest.raises(ModelError) as ei:
        compile_(m)
    assert "not connected" not in str(ei.value)


def test_input_both_connected_and_bound():
    m = ac.Model("connected_and_bound")
    k = m.add(Constant("k", k=1.0))
    src = m.add(Torque("src", tau=2.0))
    j = m.add(Inertia("j", J=1.0))
    m.connect(k.y, src.tau)
    m.connect(src.flange, j.flange_a)
    with pytest.raises(ModelError, match=r"src\.tau is connected and also bound"):
        compile_(m)


def _external_model(name="external"):
    m = ac.Model(name)
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=2.0))
    m.connect(src.flange, j.flange_a)
    return m


def test_unknown_external_input_name_at_compile_time():
    with pytest.raises(ModelError) as ei:
        compile_(_external_model(), inputs=["src.taux"])
    assert "src.taux" in str(ei.value)


def test_external_inputs_at_simulate_time():
    cm = compile_(_external_model(), inputs=["src.tau"])
    with pytest.raises(ModelError) as ei:
        ac.simulate(cm, 1.0)
    assert "src.tau" in str(ei.value) and "inputs=" in str(ei.value)
    with pytest.raises(ModelError) as ei:
        ac.simulate(cm, 1.0, inputs={"src.tau": 1.0, "src.tua": 1.0})
    assert "src.tua" in str(ei.value) and "src.tau" in str(ei.value)      # with a suggestion
    # and the external input really drives the model: J w' = 4 t  ->  w = t^2
    res = ac.simulate(cm, 1.0, inputs={"src.tau": lambda t: 4.0 * t}, n_points=11, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["j.w"] - res.t ** 2)) <= 1e-9


# -- connections ----------------------------------------------------------------------------------------------
class Slider(Component):
    """A translational element (the library has no translational domain yet)."""

    flange = TranslationalFlange(doc="Translational flange")

    def equations(self):
        return [*super().equations(), Eq(self.flange.s, 0)]


def test_connect_rotational_to_translational_flange():
    m = ac.Model("mixed")
    j = m.add(Inertia("j", J=1.0))
    s = m.add(Slider("slider"))
    with pytest.raises(ConnectError) as ei:
        m.connect(j.flange_a, s.flange)
    msg = str(ei.value)
    assert "j.flange_a" in msg and "slider.flange" in msg
    assert "RotationalFlange" in msg and "TranslationalFlange" in msg
    assert ei.value.hint and "connector class" in ei.value.hint


def test_connect_port_to_signal():
    m = ac.Model("port_signal")
    j = m.add(Inertia("j", J=1.0))
    k = m.add(Constant("k", k=1.0))
    with pytest.raises(ConnectError) as ei:
        m.connect(j.flange_a, k.y)
    msg = str(ei.value)
    assert "j.flange_a" in msg and "k.y" in msg and "signal" in msg


def test_connect_port_of_component_not_in_model():
    m = ac.Model("foreign")
    j = m.add(Inertia("j", J=1.0))
    stranger = Inertia("stranger", J=1.0)
    with pytest.raises(ConnectError) as ei:
        m.connect(j.flange_a, stranger.flange_a)
    msg = str(ei.value)
    assert "stranger" in msg and "not in model 'foreign'" in msg and "m.add(" in msg


def test_connect_same_port_twice_and_non_ports():
    m = ac.Model("odd")
    j = m.add(Inertia("j", J=1.0))
    with pytest.raises(ConnectError, match=r"j\.flange_a appears twice"):
        m.connect(j.flange_a, j.flange_a)
    with pytest.raises(ConnectError, match="not a port or signal"):
        m.connect(j.flange_a, "j.flange_b")


def test_disabled_port():
    g = IdealGear("g", ratio=2.0)
    with pytest.raises(ModelError) as ei:
        g.support
    assert "g.support" in str(ei.value) and ei.value.hint and "use_support" in ei.value.hint


def test_duplicate_component_names():
    m = ac.Model("dupes")
    m.add(Inertia("j", J=1.0))
    with pytest.raises(ModelError) as ei:
        m.add(Inertia("j", J=2.0))
    assert "'j'" in str(ei.value) and "dupes" in str(ei.value)
    assert ei.value.hint and "unique" in ei.value.hint
    assert not isinstance(ei.value, (ConnectError, ParameterError))


def test_invalid_names():
    with pytest.raises(ModelError) as ei:
        Inertia("1j", J=1.0)
    assert "'1j'" in str(ei.value) and ei.value.hint
    with pytest.raises(ModelError):
        ac.Model("")


def test_component_already_in_another_model():
    j = Inertia("j", J=1.0)
    ac.Model("first").add(j)
    with pytest.raises(ModelError, match="already belongs to model 'first'"):
        ac.Model("second").add(j)


# -- parameters -----------------------------------------------------------------------------------------------
def _grounded_inertia(name, J):
    m = ac.Model(name)
    j = m.add(Inertia("body", J=J))
    sd = m.add(SpringDamper("sd", c=10.0, d=1.0))
    f = m.add(Fixed("f"))
    m.connect(f.flange, sd.flange_a)
    m.connect(sd.flange_b, j.flange_a)
    return m


def test_negative_inertia():
    with pytest.raises(ParameterError) as ei:
        compile_(_grounded_inertia("negative", -1.0))
    msg = str(ei.value)
    assert "body.J" in msg and "-1" in msg and ">= 0" in msg and "Inertia 'body'" in msg
    assert ei.value.hint


def test_nan_parameter():
    with pytest.raises(ParameterError) as ei:
        compile_(_grounded_inertia("not_a_number", float("nan")))
    assert "body.J is NaN" in str(ei.value)


def test_negative_parameter_is_caught_on_a_cache_hit_too(tmp_path):
    ac.compile_model(_grounded_inertia("cached_bounds", 1.0), cache_dir=tmp_path)
    with pytest.raises(ParameterError, match=r"body\.J"):
        ac.compile_model(_grounded_inertia("cached_bounds", -1.0), cache_dir=tmp_path)


def test_missing_required_parameter():
    with pytest.raises(ParameterError) as ei:
        Inertia("j")
    msg = str(ei.value)
    assert "Inertia 'j'" in msg and "J" in msg and "Moment of inertia" in msg
    assert ei.value.hint and "Inertia('j', J=...)" in ei.value.hint


def test_non_numeric_and_unknown_arguments():
    with pytest.raises(ParameterError, match=r"j\.J"):
        Inertia("j", J="heavy")
    with pytest.raises(ModelError) as ei:
        Inertia("j", J=1.0, K=2.0)
    assert "K" in str(ei.value) and ei.value.hint and "J" in ei.value.hint


@pytest.fixture(scope="module")
def grounded():
    return ac.compile_model(_grounded_inertia("grounded_inertia", 1.0), cache=False)


def test_simulate_params_errors(grounded):
    with pytest.raises(ParameterError) as ei:
        ac.simulate(grounded, 0.1, params={"sd.cc": 3.0})
    assert "sd.cc" in str(ei.value) and "sd.c" in str(ei.value)          # did you mean sd.c
    with pytest.raises(ParameterError) as ei:
        ac.simulate(grounded, 0.1, params={"sd.c": -3.0})
    assert "sd.c" in str(ei.value) and ">= 0" in str(ei.value)
    with pytest.raises(ParameterError) as ei:
        ac.simulate(grounded, 0.1, params={"body.J": math.nan})
    assert "body.J is NaN" in str(ei.value)
    with pytest.raises(ParameterError) as ei:       # all problems collected, raised once
        ac.simulate(grounded, 0.1, params={"sd.c": -1.0, "nothing.here": 1.0})
    assert len(ei.value.problems) == 2


def test_compile_and_simulate_type_errors(grounded):
    with pytest.raises(TypeError, match="already compiled"):
        ac.compile_model(grounded)
    with pytest.raises(TypeError):
        ac.compile_model("not a model")
    with pytest.raises(TypeError, match="compile_model"):
        ac.simulate(_grounded_inertia("uncompiled", 1.0), 1.0)
    with pytest.raises(ModelError, match="t_end"):
        ac.simulate(grounded, 0.0)


# -- initial values -------------------------------------------------------------------------------------------
def test_x0_unknown_name(grounded):
    with pytest.raises(ModelError) as ei:
        ac.simulate(grounded, 0.1, x0={"body.omega": 1.0})
    assert "body.omega" in str(ei.value) and "grounded_inertia" in str(ei.value)


def test_x0_non_state_fixes_the_state(grounded):
    assert "body.w" not in grounded.state_names      # relative states of the SpringDamper were chosen
    res = ac.simulate(grounded, 0.1, x0={"body.w": 10.0})
    assert res["body.w"][0] == pytest.approx(10.0, rel=1e-12)
    assert res["sd.w_rel"][0] == pytest.approx(10.0, abs=1e-9)


@pytest.fixture(scope="module")
def geared():
    m = ac.Model("geared_x0")
    src = m.add(Torque("src", tau=1.0))
    j1 = m.add(Inertia("j1", J=0.1))
    gear = m.add(IdealGear("gear", ratio=4.0))
    j2 = m.add(Inertia("j2", J=2.0))
    m.connect(src.flange, j1.flange_a)
    m.connect(j1.flange_b, gear.flange_a)
    m.connect(gear.flange_b, j2.flange_a)
    return ac.compile_model(m, cache=False)


def test_x0_with_a_parameter_name_points_to_params(grounded):
    with pytest.raises(ModelError) as ei:
        ac.simulate(grounded, 0.1, x0={"sd.c": 3.0})
    assert "sd.c" in str(ei.value) and "param" in str(ei.value).lower()


def test_x0_conflicting_values_across_a_rigid_gear(geared):
    with pytest.raises(ModelError) as ei:
        ac.simulate(geared, 0.1, x0={"j1.w": 10.0, "j2.w": 10.0})
    msg = str(ei.value)
    assert "Conflicting" in msg and "j1.w" in msg and "geared_x0" in msg
    assert ei.value.hint


def test_x0_consistent_values_across_a_rigid_gear(geared):
    res = ac.simulate(geared, 0.1, x0={"j1.w": 8.0, "j2.w": 2.0})
    assert res["j1.w"][0] == pytest.approx(8.0) and res["j2.w"][0] == pytest.approx(2.0)
    res = ac.simulate(geared, 0.1, x0={"j1.w": 10.0})
    assert res["j1.w"][0] == pytest.approx(10.0) and res["j2.w"][0] == pytest.approx(2.5)


def test_unknown_result_name(grounded):
    res = ac.simulate(grounded, 0.1)
    with pytest.raises(KeyError, match="body.omega"):
        res["body.omega"]


@pytest.mark.parametrize("kw, text", [
    (dict(method="bdf"), "did you mean 'BDF'"),
    (dict(method=42), "OdeSolver class"),
    (dict(rtol=-1e-6), "rtol = -1e-06 must be a positive number"),
    (dict(atol=[1e-6, 1e-6, 1e-6]), "one per state (2: s.phi_rel, s.w_rel)"),
    (dict(max_step=0.0), "max_step = 0.0 must be positive"),
    (dict(t_eval=[0.0, 2.0]), "within [t_start, t_end] = [0, 1]"),
    (dict(n_points=1), "n_points = 1 must be at least 2"),
    (dict(x0={"j.w": "fast"}), "j.w = 'fast' is not a number"),
    (dict(x0={"j.w": float("nan")}), "j.w = nan is not finite"),
])
def test_bad_simulation_options_are_model_errors_naming_the_option(kw, text):
    from acausal.library.rotational import Fixed, Inertia, SpringDamper
    m = ac.Model("m")
    j = m.add(Inertia("j", J=1.0))
    s = m.add(SpringDamper("s", c=10.0, d=1.0))
    g = m.add(Fixed("g"))
    m.connect(j.flange_b, s.flange_a)
    m.connect(s.flange_b, g.flange)
    with pytest.raises(ModelError) as exc:
        ac.simulate(ac.compile_model(m), 1.0, **kw)
    assert text in str(exc.value)


# -- an explicit method held at its stability limit ----------------------------------------------------------
def stiff_damped_model():
    """An inertia on a damper of 1e28 N*m*s/rad: RK45's stable step is ~3e-28 s (|h*lambda| < 3.3). Also
    timed by benchmarks/failure_paths.py."""
    m = ac.Model("stiff_damped")
    j = m.add(Inertia("j", J=1.0))
    d = m.add(Damper("d", d=1e28))
    f = m.add(Fixed("f"))
    m.connect(j.flange_a, d.flange_a)
    m.connect(d.flange_b, f.flange)
    return compile_(m)


@pytest.fixture(scope="module")
def stiff_damped():
    return stiff_damped_model()


@pytest.mark.parametrize("how", ["kernel", "kernel_t_eval", "python", "scipy_class"])
def test_an_explicit_method_stalled_by_stiffness_fails_naming_the_rate_and_bdf(stiff_damped, how, monkeypatch):
    """The run ends with a SimulationError that gives the step size, the steps it would need and the hint to
    use an implicit method, on every explicit path (the compiled kernel with and without output times, the
    Python RK45 loop, a scipy solver class), instead of running, and filling memory, for ever."""
    import scipy.integrate
    kw = {}
    if how == "kernel_t_eval":
        kw["n_points"] = 11
    elif how == "python":
        monkeypatch.setenv("ACAUSAL_JIT", "0")
    elif how == "scipy_class":
        kw["method"] = scipy.integrate.RK23
    with pytest.raises(SimulationError, match=r"took \d+ steps of .* s on average(.|\n)*needs .*e\+\d+ steps"
                                              r"(.|\n)*Hint: .*stiff .*BDF") as err:
        ac.simulate(stiff_damped, t_end=1.0, x0={"j.w": 1.0}, **kw)
    assert err.value.t is not None and err.value.t < 1e-15
    res = ac.simulate(stiff_damped, t_end=1.0, x0={"j.w": 1.0}, method="BDF")        # an implicit method takes it in stride
    assert abs(res["j.w"][-1]) < 1e-12


def test_stalled_rule_by_hand():
    """`segment.stalled`: nothing before STALL_STEPS steps; after them a failure only when the projected steps
    exceed STALL_PROJECTED, and never when the steps are as long as max_step allows."""
    from acausal.simulate.segment import STALL_PROJECTED, STALL_STEPS, stalled
    n = STALL_STEPS
    assert stalled(n - 1, 0.0, 1e-30, 1.0) is None                          # too few steps to judge
    assert stalled(n, 0.0, n * 1.0 / (0.5 * STALL_PROJECTED), 1.0) is None  # projected 5e8 steps: a long run
    why = stalled(n, 2.0, 2.0 + n * 1e-12, 3.0, "RK23")                     # projected 1e12
    assert why.startswith(f"RK23 took {n} steps of 1e-12 s") and "needs 1e+12 steps" in why
    assert stalled(n, 0.0, n * 1e-12, 1.0, max_step=1e-12) is None          # what the caller asked for
    assert "needs inf steps" in stalled(n, 0.0, 0.0, 1.0)                  # no progress at all


def test_bdf_with_output_times_returns_to_the_stall_check_and_resumes_exactly(stiff_damped, monkeypatch):
    """The BDF kernel with output times hands control back every STALL_STEPS steps (so a stalled segment can
    be stopped) and resumes where it was: with that chunk made 7 steps, the same run to the same bits."""
    import importlib
    jit_bdf = importlib.import_module("acausal.simulate._jit_bdf")
    kw = dict(x0={"j.w": 1.0}, method="BDF", n_points=50)
    want = ac.simulate(stiff_damped, t_end=1.0, **kw)
    assert want.stats["nsteps"] > 14
    py = jit_bdf.bdf_segment.py_func                    # the same kernel in Python, with a chunk of 7 steps
    monkeypatch.setitem(py.__globals__, "STALL_STEPS", 7)
    returns = []

    def small(*a):
        out = py(*a)
        returns.append(out[0])
        return out
    monkeypatch.setattr(jit_bdf, "bdf_segment", small)
    got = ac.simulate(stiff_damped, t_end=1.0, **kw)
    assert returns.count(jit_bdf.FULL) >= want.stats["nsteps"] // 7 - 1 and returns[-1] != jit_bdf.FULL
    assert got.stats["nsteps"] == want.stats["nsteps"]
    for name in ("j.w", "j.phi"):
        assert np.array_equal(got[name], want[name])
