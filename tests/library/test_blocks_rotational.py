"""Signal blocks (acausal.library.blocks) and rotational sources, checked against the MSL definitions
(shared/reference/msl/README.md, "Signal blocks" and section 2) and closed-form integrals.

Every source drives a Torque on an Inertia, so besides the block output y the inertia speed
w(t) = (1/J) * integral of y is checked: a time event located late or early shows up there.
"""

import inspect
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy.integrate import quad

import acausal as ac
from acausal import Component
from acausal.lang.connectors import Connector
from acausal.errors import ParameterError
from acausal.library import blocks, rotational
from acausal.library.blocks import Add, Constant, Feedback, Gain, Product, Pulse, Ramp, Sine, Step, TimeTable
from acausal.library.rotational import Fixed, IdealGear, Inertia, Speed, Torque

J = 2.0
TIGHT = dict(rtol=1e-10, atol=1e-12)
EPS = 1e-12          # offset used to evaluate left and right limits of the definitions


def drive(block, name=None):
    """block.y -> Torque -> Inertia(J), compiled."""
    m = ac.Model(name or f"drive_{block.name}")
    m.add(block)
    src = m.add(Torque("src"))
    body = m.add(Inertia("body", J=J))
    m.connect(block.y, src.tau)
    m.connect(src.flange, body.flange_a)
    return ac.compile_model(m)


def sample_times(t_end, events, n=81, delta=1e-6):
    """An even grid plus every event instant and points just before and after it."""
    ev = np.asarray(events, dtype=float)
    pts = np.concatenate([np.linspace(0.0, t_end, n), ev, ev - delta, ev + delta])
    return np.unique(pts[(pts >= 0.0) & (pts <= t_end)])


def expected_at(res, f):
    """f evaluated at the result's times; at a repeated (event) time the first row is the value just before
    the event and the second the value just after it."""
    t = res.t
    first = np.r_[t[1:] == t[:-1], False]
    second = np.r_[False, t[1:] == t[:-1]]
    shift = np.where(first, -EPS, np.where(second, EPS, 0.0))
    return np.array([f(tt + s) for tt, s in zip(t, shift)])


def assert_events_duplicated(res, events):
    t = res.t
    for te in events:
        hits = np.nonzero(t == te)[0]
        assert len(hits) == 2, f"event {te} appears {len(hits)} times in the result"


def check_source(res, f, W, events, tol_y=1e-9, tol_w=1e-9):
    y = res["blk.y"]
    assert np.max(np.abs(y - expected_at(res, f))) <= tol_y
    w_exp = np.array([W(tt) for tt in res.t]) / J
    assert np.max(np.abs(res["body.w"] - w_exp)) <= tol_w * max(1.0, np.max(np.abs(w_exp)))
    assert_events_duplicated(res, events)


# -- sources --------------------------------------------------------------------------------------------------
def test_constant():
    cm = drive(Constant("blk", k=2.5))
    res = ac.simulate(cm, 1.0, n_points=11, **TIGHT)
    check_source(res, lambda t: 2.5, lambda t: 2.5 * t, [])
    res = ac.simulate(cm, 1.0, params={"blk.k": -1.0}, n_points=11, **TIGHT)
    check_source(res, lambda t: -1.0, lambda t: -t, [])


def test_step_is_an_exact_time_event():
    h, off, t0 = 3.0, 0.5, 0.5
    cm = drive(Step("blk", height=h, offset=off, start_time=t0))
    f = lambda t: off + (0.0 if t < t0 else h)                     # noqa: E731  (MSL: t < t0 ? 0 : height)
    W = lambda t: off * t + h * max(t - t0, 0.0)                    # noqa: E731
    res = ac.simulate(cm, 1.0, t_eval=sample_times(1.0, [t0]), **TIGHT)
    check_source(res, f, W, [t0], tol_w=1e-13)
    i = np.nonzero(res.t == t0)[0]
    assert res["blk.y"][i[0]] == off and res["blk.y"][i[1]] == off + h
    # just before / after
    k = np.searchsorted(res.t, t0 - 1e-6)
    assert res.t[k] == pytest.approx(t0 - 1e-6) and res["blk.y"][k] == off
    k = np.searchsorted(res.t, t0 + 1e-6)
    assert res.t[k] == pytest.approx(t0 + 1e-6) and res["blk.y"][k] == off + h
    # exactly the ramp after the step: w = (off t + h (t - t0)) / J, to round-off
    after = res.t > t0
    assert np.max(np.abs(res["body.w"][after] - (off * res.t[after] + h * (res.t[after] - t0)) / J)) <= 1e-13
    # without t_eval (solver steps): the integrator stops at the step
    res = ac.simulate(cm, 1.0, **TIGHT)
    assert res.stats["n_segments"] == 2
    check_source(res, f, W, [t0], tol_w=1e-13)


def test_step_start_time_is_a_runtime_parameter():
    cm = drive(Step("blk", height=3.0, start_time=0.5))
    res = ac.simulate(cm, 1.0, params={"blk.start_time": 0.7}, t_eval=sample_times(1.0, [0.7]), **TIGHT)
    check_source(res, lambda t: 0.0 if t < 0.7 else 3.0, lambda t: 3.0 * max(t - 0.7, 0.0), [0.7], tol_w=1e-13)


def test_step_at_time_zero():
    cm = drive(Step("blk", height=3.0, start_time=0.0))
    res = ac.simulate(cm, 1.0, n_points=11, **TIGHT)
    assert res["blk.y"][0] == 3.0
    assert np.max(np.abs(res["body.w"] - 1.5 * res.t)) <= 1e-13


def test_ramp():
    h, d, off, t0 = 2.0, 0.5, 0.1, 0.3
    cm = drive(Ramp("blk", height=h, duration=d, offset=off, start_time=t0))

    def f(t):
        return off + (0.0 if t < t0 else h * (t - t0) / d if t < t0 + d else h)

    def W(t):
        if t < t0:
            r = 0.0
        elif t < t0 + d:
            r = (t - t0) ** 2 / (2 * d)
        else:
            r = d / 2 + (t - t0 - d)
        return off * t + h * r

    res = ac.simulate(cm, 1.2, t_eval=sample_times(1.2, [t0, t0 + d]), **TIGHT)
    check_source(res, f, W, [t0, t0 + d])
    assert res.stats["n_segments"] == 3


def test_sine():
    A, fr, ph, off, t0 = 2.0, 3.0, 0.4, 0.5, 0.2
    cm = drive(Sine("blk", amplitude=A, f=fr, phase=ph, offset=off, start_time=t0))

    def f(t):
        return off + (0.0 if t < t0 else A * math.sin(2 * math.pi * fr * (t - t0) + ph))

    def W(t):
        if t < t0:
            return off * t
        return off * t + A / (2 * math.pi * fr) * (math.cos(ph) - math.cos(2 * math.pi * fr * (t - t0) + ph))

    res = ac.simulate(cm, 1.0, t_eval=sample_times(1.0, [t0], n=201), **TIGHT)
    check_source(res, f, W, [t0])
    # the defaults: y = sin(2 pi t), no jump at 0
    cm = drive(Sine("blk"), name="drive_default_sine")
    res = ac.simulate(cm, 1.0, n_points=51, **TIGHT)
    check_source(res, lambda t: math.sin(2 * math.pi * t), lambda t: (1 - math.cos(2 * math.pi * t)) / (2 * math.pi),
                 [])


def pulse_fns(A, width, T, off, t0):
    on = width * T / 100.0
    t0_, T_, on_ = Fraction(t0), Fraction(T), Fraction(width) * Fraction(T) / 100

    def f(t):
        # on or off in exact arithmetic, as the switching instants are (`pulse_events`)
        t_ = Fraction(t)
        if t_ < t0_:
            return off
        k = math.floor((t_ - t0_) / T_)
        return off + (A if (t_ - t0_) - k * T_ < on_ else 0.0)

    def W(t):
        if t < t0:
            return off * t
        k = math.floor((t - t0) / T)
        return off * t + A * (k * on + min((t - t0) - k * T, on))

    return f, W


def pulse_events(width, T, t0, t_end):
    """The switching instants: t0 + k T and t0 + k T + width T / 100, each the double nearest to its exact
    value at the parameters' doubles, as the simulator computes them (docs/modes_and_events.md, "Time
    events"; exact rational arithmetic here)."""
    t0_, T_, on_ = Fraction(t0), Fraction(T), Fraction(width) * Fraction(T) / 100
    ev = []
    k = 0
    while t0_ + k * T_ < t_end:
        ev += [float(t0_ + k * T_), float(t0_ + k * T_ + on_)]
        k += 1
    return [e for e in ev if 0 < e < t_end]


def test_pulse():
    A, width, T, off, t0 = 2.0, 30.0, 0.4, -1.0, 0.1
    cm = drive(Pulse("blk", amplitude=A, width=width, period=T, offset=off, start_time=t0))
    f, W = pulse_fns(A, width, T, off, t0)
    events = pulse_events(width, T, t0, 2.0)
    assert len(events) == 10
    res = ac.simulate(cm, 2.0, t_eval=sample_times(2.0, events), **TIGHT)
    check_source(res, f, W, events)
    # without t_eval
    res = ac.simulate(cm, 2.0, **TIGHT)
    check_source(res, f, W, events)


def test_pulse_period_and_width_are_runtime_parameters():
    cm = drive(Pulse("blk", amplitude=1.0, width=50.0, period=0.2))
    params = {"blk.period": 0.3, "blk.width": 20.0}
    f, W = pulse_fns(1.0, 20.0, 0.3, 0.0, 0.0)
    events = pulse_events(20.0, 0.3, 0.0, 1.0)
    res = ac.simulate(cm, 1.0, params=params, **TIGHT)
    check_source(res, f, W, events)
    res = ac.simulate(cm, 1.0, params=params, t_eval=sample_times(1.0, events), **TIGHT)
    check_source(res, f, W, events)


@pytest.mark.parametrize("n_points", [10, 101])
def test_time_events_with_t_eval_not_containing_them(n_points):
    """t_eval is an output grid only: it must not change the solution."""
    cm = drive(Pulse("blk", amplitude=1.0, width=50.0, period=0.2))
    f, W = pulse_fns(1.0, 50.0, 0.3, 0.0, 0.0)
    res = ac.simulate(cm, 1.0, params={"blk.period": 0.3}, n_points=n_points, **TIGHT)
    w_exp = np.array([W(tt) for tt in res.t]) / J
    assert np.max(np.abs(res["body.w"] - w_exp)) <= 1e-9


def test_timetable():
    table = [[0.0, 0.0], [0.5, 1.0], [0.5, 2.0], [1.0, 0.0], [1.4, 0.5]]
    off = 0.1
    cm = drive(TimeTable("blk", table=table, offset=off))
    tt = np.array(table)

    def f(t):
        if t < tt[0, 0]:
            return off + tt[0, 1]
        for (t_a, y_a), (t_b, y_b) in zip(tt[:-1], tt[1:]):
            if t_b > t_a and t < t_b:
                return off + y_a + (y_b - y_a) * (t - t_a) / (t_b - t_a)
        return off + tt[-1, 1]

    def W(t):
        return quad(f, 0.0, t, points=[x for x in tt[:, 0] if 0 < x < t] or None, epsabs=1e-13, limit=200)[0] \
            if t > 0 else 0.0

    events = [0.5, 1.0, 1.4]
    res = ac.simulate(cm, 2.0, t_eval=sample_times(2.0, events, n=41), **TIGHT)
    check_source(res, f, W, [0.5])                  # a jump at 0.5; kinks at 1.0 and 1.4
    assert np.all(np.isin(events, res.t))


def test_timetable_validates_its_table():
    with pytest.raises(ParameterError) as ei:
        TimeTable("bad", table=[[0, 0], [1, 1], [0.5, 2]])
    assert "bad" in str(ei.value) and ei.value.hint
    with pytest.raises(ParameterError):
        TimeTable("bad", table=[1, 2, 3])


# -- math blocks ----------------------------------------------------------------------------------------------
def test_gain_add_feedback_product():
    m = ac.Model("signal_chain")
    k = m.add(Constant("k", k=2.0))
    s = m.add(Sine("s", amplitude=1.0, f=1.0))
    g = m.add(Gain("g", k=3.0))
    a = m.add(Add("a", k1=2.0, k2=-0.5))
    fb = m.add(Feedback("fb"))
    p = m.add(Product("p"))
    src = m.add(Torque("src"))
    body = m.add(Inertia("body", J=J))
    m.connect(s.y, g.u, fb.u2)                     # one output driving two inputs
    m.connect(g.y, a.u1)
    m.connect(k.y, a.u2, p.u2)
    m.connect(a.y, fb.u1)
    m.connect(fb.y, p.u1)
    m.connect(p.y, src.tau)
    m.connect(src.flange, body.flange_a)
    cm = ac.compile_model(m)
    res = ac.simulate(cm, 1.0, n_points=101, **TIGHT)
    S = np.sin(2 * np.pi * res.t)
    close = dict(rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["g.y"], 3 * S, **close)                     # y = k u
    np.testing.assert_allclose(res["a.y"], 2 * (3 * S) - 0.5 * 2.0, **close)   # y = k1 u1 + k2 u2
    np.testing.assert_allclose(res["fb.y"], (6 * S - 1) - S, **close)          # y = u1 - u2
    np.testing.assert_allclose(res["p.y"], (5 * S - 1) * 2.0, **close)         # y = u1 u2
    # J w' = 10 sin(2 pi t) - 2
    w = (10 * (1 - np.cos(2 * np.pi * res.t)) / (2 * np.pi) - 2 * res.t) / J
    assert np.max(np.abs(res["body.w"] - w)) <= 1e-9
    res = ac.simulate(cm, 1.0, params={"g.k": -1.0, "a.k2": 0.0}, n_points=11, **TIGHT)
    np.testing.assert_allclose(res["p.y"], 2.0 * (-2 * np.sin(2 * np.pi * res.t) - np.sin(2 * np.pi * res.t)), **close)


# -- rotational sources ---------------------------------------------------------------------------------------
def speed_model(name, **speed_kw):
    m = ac.Model(name)
    sp = m.add(Speed("sp", **speed_kw))
    body = m.add(Inertia("body", J=J))
    m.connect(sp.flange, body.flange_a)
    return m, sp


def test_speed_exact_with_bound_expression():
    m, _ = speed_model("speed_exact", exact=True, w_ref=3.0 * ac.sin(2 * ac.t))
    cm = ac.compile_model(m)
    assert len(cm.state_names) == 1                          # the speed is prescribed: only the angle is free
    res = ac.simulate(cm, 1.0, n_points=101, **TIGHT)
    t = res.t
    assert np.max(np.abs(res["body.w"] - 3 * np.sin(2 * t))) <= 1e-12
    assert np.max(np.abs(res["body.a"] - 6 * np.cos(2 * t))) <= 1e-12       # w_ref differentiated symbolically
    assert np.max(np.abs(res["body.phi"] - 1.5 * (1 - np.cos(2 * t)))) <= 1e-9
    # the source pushes the body: the cut torque into the source is -J a
    assert np.max(np.abs(res["sp.flange.tau"] + J * 6 * np.cos(2 * t))) <= 1e-11


def test_speed_exact_driven_by_blocks():
    m = ac.Model("speed_exact_sine")
    s = m.add(Sine("s", amplitude=3.0, f=1.0 / np.pi))       # 3 sin(2 t)
    sp = m.add(Speed("sp", exact=True))
    body = m.add(Inertia("body", J=J))
    m.connect(s.y, sp.w_ref)
    m.connect(sp.flange, body.flange_a)
    res = ac.simulate(ac.compile_model(m), 1.0, n_points=51, **TIGHT)
    assert np.max(np.abs(res["body.w"] - 3 * np.sin(2 * res.t))) <= 1e-12
    assert np.max(np.abs(res["body.a"] - 6 * np.cos(2 * res.t))) <= 1e-12

    m = ac.Model("speed_exact_ramp")
    r = m.add(Ramp("r", height=2.0, duration=0.5, start_time=0.2))
    sp = m.add(Speed("sp", exact=True))
    body = m.add(Inertia("body", J=J))
    m.connect(r.y, sp.w_ref)
    m.connect(sp.flange, body.flange_a)
    res = ac.simulate(ac.compile_model(m), 1.0, t_eval=sample_times(1.0, [0.2, 0.7]), **TIGHT)
    w = lambda t: 0.0 if t < 0.2 else 4.0 * (t - 0.2) if t < 0.7 else 2.0       # noqa: E731
    a = lambda t: 0.0 if t < 0.2 else 4.0 if t < 0.7 else 0.0                   # noqa: E731
    assert np.max(np.abs(res["body.w"] - expected_at(res, w))) <= 1e-10
    assert np.max(np.abs(res["body.a"] - expected_at(res, a))) <= 1e-12
    assert_events_duplicated(res, [0.2, 0.7])


def test_speed_filtered():
    m, _ = speed_model("speed_filtered", w_ref=5.0, f_crit=2.0)
    cm = ac.compile_model(m)
    for fc in (2.0, 7.0):
        res = ac.simulate(cm, 1.0, params={"sp.f_crit": fc}, n_points=101, **TIGHT)
        # w' = 2 pi f_crit (w_ref - w), w(0) = 0
        w = 5.0 * (1 - np.exp(-2 * np.pi * fc * res.t))
        assert np.max(np.abs(res["body.w"] - w)) <= 1e-8
        assert np.max(np.abs(res["sp.flange.tau"] + J * res["body.a"])) <= 1e-9
    with pytest.raises(ParameterError, match=r"sp\.f_crit"):
        ac.simulate(cm, 1.0, params={"sp.f_crit": 0.0})      # strictly positive


def test_speed_with_support_reaction():
    m, sp = speed_model("speed_support", w_ref=5.0, f_crit=2.0, use_support=True)
    f = m.add(Fixed("fixed"))
    m.connect(sp.support, f.flange)
    res = ac.simulate(ac.compile_model(m), 1.0, n_points=51, **TIGHT)
    assert np.max(np.abs(res["body.w"] - 5.0 * (1 - np.exp(-4 * np.pi * res.t)))) <= 1e-8
    assert np.max(np.abs(res["sp.support.tau"] + res["sp.flange.tau"])) <= 1e-12


def test_torque_and_gear_supports_conserve_angular_momentum():
    """Source and gear react on a free housing: everything is internal, so the total momentum stays 0."""
    m = ac.Model("free_housing")
    housing = m.add(Inertia("housing", J=5.0))
    src = m.add(Torque("src", tau=3.0, use_support=True))
    ja, gear, jb = m.add(Inertia("ja", J=0.1)), m.add(IdealGear("gear", ratio=4.0, use_support=True)), \
        m.add(Inertia("jb", J=2.0))
    m.connect(src.flange, ja.flange_a)
    m.connect(ja.flange_b, gear.flange_a)
    m.connect(gear.flange_b, jb.flange_a)
    m.connect(src.support, housing.flange_a)
    m.connect(gear.support, housing.flange_b)
    res = ac.simulate(ac.compile_model(m), 1.0, n_points=21, **TIGHT)
    momentum = 0.1 * res["ja.w"] + 2.0 * res["jb.w"] + 5.0 * res["housing.w"]
    assert np.max(np.abs(momentum)) <= 1e-10
    assert np.max(np.abs(res["housing.w"])) > 0.1                     # the housing does turn
    rel = res["ja.phi"] - res["housing.phi"] - 4.0 * (res["jb.phi"] - res["housing.phi"])
    assert np.max(np.abs(rel)) <= 1e-12
    assert np.max(np.abs(res["src.support.tau"] - 3.0)) <= 1e-12      # MSL: reaction -u acts on the support


# -- declarations ---------------------------------------------------------------------------------------------
def _library_modules():
    """Every module of acausal.library (found with pkgutil, so a new module is checked automatically)."""
    import importlib
    import pkgutil

    import acausal.library as lib
    return [importlib.import_module(i.name) for i in sorted(pkgutil.iter_modules(lib.__path__, "acausal.library."),
                                                            key=lambda i: i.name)]


LIBRARY_MODULES = _library_modules()
LIBRARY_CLASSES = [c for mod in LIBRARY_MODULES for _, c in inspect.getmembers(mod, inspect.isclass)
                   if issubclass(c, Component)
                   and (c.__module__ == mod.__name__ or c.__module__.startswith(mod.__name__ + "."))]


def _class_id(c):
    return f"{c.__module__.rsplit('.', 1)[-1]}.{c.__name__}"


def test_library_classes_found():
    names = {c.__name__ for c in LIBRARY_CLASSES}
    assert {"Inertia", "SpringDamper", "IdealGear", "Fixed", "Torque", "Speed", "Constant", "Step", "Ramp", "Sine",
            "Pulse", "TimeTable", "Gain", "Add", "Feedback", "Product"} <= names


def test_every_library_module_is_checked():
    names = {m.__name__ for m in LIBRARY_MODULES}
    assert {"acausal.library.rotational", "acausal.library.blocks"} <= names
    assert all(any(c.__module__ == m.__name__ or c.__module__.startswith(m.__name__ + ".") for c in LIBRARY_CLASSES)
               for m in LIBRARY_MODULES)
    assert {c.__module__ for c in LIBRARY_CLASSES} >= {"acausal.library.rotational.friction",
                                                        "acausal.library.rotational.gears"}


@pytest.mark.parametrize("cls", LIBRARY_CLASSES, ids=_class_id)
def test_every_declaration_has_unit_and_doc(cls):
    assert cls._own_doc, f"{cls.__name__} has no docstring of its own"
    for name, decl in cls._declarations.items():
        assert isinstance(decl.doc, str) and decl.doc.strip(), f"{cls.__name__}.{name} has no doc"
        if isinstance(decl, Connector):
            for field, fd in type(decl).fields().items():
                assert fd.unit and fd.doc, f"{type(decl).__name__}.{field}"
        else:
            assert isinstance(decl.unit, str) and decl.unit.strip(), f"{cls.__name__}.{name} has no unit"


def _undocumented(classes):
    return [f"{c.__name__}.{name}" for c in classes for name in c._declarations
            if f"\n{name} : " not in "\n" + c.__doc__]


def test_generated_doc_lists_the_declarations_of_plain_components():
    plain = [c for c in LIBRARY_CLASSES if not any(type(d).__name__ == "Mode" for d in c._declarations.values())]
    assert plain and _undocumented(plain) == []


def test_generated_doc_lists_mode_declarations():
    hybrid = [c for c in LIBRARY_CLASSES if any(type(d).__name__ == "Mode" for d in c._declarations.values())]
    assert hybrid and _undocumented(hybrid) == []
