"""The drag library (issue 14, acausal.library.drag) against independent checks.

* D9-D12 of shared/physics/dct_physics.md section 2.3 (closed forms evaluated by hand there), from each element's
  law and from the compiled model;
* the ASTM D341 (Walther) law against a published worked example;
* sign: every torque opposes its relative speed, is odd in it and vanishes at 0;
* energy balance of a spinning inertia decelerated by each element (kinetic energy lost = integral of loss_power)
  and the closed-form exponential decay of the linear (Petroff) element;
* the linearised damping against central finite differences of the torque and against the compiled model's
  own linearisation (A = -c/J for an inertia on a drag);
* one oil temperature moving every element without recompiling; parameter errors.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal import Eq, Variable, der
from acausal.errors import ModelError, ParameterError
from acausal.library.drag import (DEFAULT_OIL, BearingDrag, ConcentricShaftDrag, GearChurning, GearMeshFriction,
                                  Oil, PartialDragBetweenFlanges, RoadLoad, WetClutchDrag, damping_by_state,
                                  damping_table, ohlendorf_loss_factor, walther_constants)
from acausal.library.rotational import Fixed, Inertia

T40 = 313.15


def oil_with(nu: float, T: float = T40) -> Oil:
    """An oil whose kinematic viscosity at T is exactly nu [m**2/s] (a Walther point), density 850 at any T."""
    return Oil(nu_1=nu, T_1=T, nu_2=2.5e-6, T_2=T + 80.0, rho_ref=850.0, alpha=0.0, name="test oil")


ELEMENTS = {
    "bearing": lambda name: BearingDrag(name),
    "mesh": lambda name: GearMeshFriction(name),
    "churning": lambda name: GearChurning(name),
    "clutch": lambda name: WetClutchDrag(name),
    "concentric": lambda name: ConcentricShaftDrag(name),
    "road": lambda name: RoadLoad(name),
}
SPEEDS = (-400.0, -50.0, -1.0, -1e-3, 1e-3, 0.3, 1.0, 50.0, 120.0, 250.0, 400.0, 1000.0)


def metered(element):
    """The element with an extra state E_loss = integral of loss_power (exact up to the solver tolerance)."""
    cls = type(element)
    sub = type(f"Metered{cls.__name__}", (cls,), {
        "E_loss": Variable(unit="J", doc="Energy dissipated since t = 0", start=0.0),
        "equations": lambda self: [*cls.equations(self), Eq(der(self.E_loss), self.loss_power)],
    })
    kwargs = {k: element.value(k) for k in element.declarations(ac.Parameter)}
    kwargs.update({k: getattr(element, k) for k in element.declarations(ac.Option)})
    return sub(element.name, **kwargs)


def spin_model(element, J: float):
    """Inertia J on the element (the element's other side fixed): a spinning body slowed by drag."""
    m = ac.Model(f"spin_{type(element).__name__}")
    j = m.add(Inertia("j", J=J))
    d = m.add(element)
    if isinstance(element, PartialDragBetweenFlanges):
        f = m.add(Fixed("f"))
        m.connect(f.flange, d.flange_a)
        m.connect(d.flange_b, j.flange_a)
    else:
        m.connect(j.flange_a, d.flange)
    return m


_COMPILED = {}


def compiled_spin(key):
    """Compiled spin model of a metered default element (compiled once per test session)."""
    if key not in _COMPILED:
        J = 2000.0 if key == "road" else 0.01
        _COMPILED[key] = (ac.compile_model(spin_model(metered(ELEMENTS[key]("d")), J), cache=False), J)
    return _COMPILED[key]


# -- D9-D12 --------------------------------------------------------------------------------------------------
def d_value_cases():
    mu = 0.01                                             # D11, D12: 0.01 Pa s = 850 kg/m**3 * nu
    return {
        # D9: Cr = 0.015, rho_air = 1.2, m = 1600, Cd = 0.4, A = 3, r = 0.312, v = 20 m/s -> wheel torque 163.3 N m
        "D9": (RoadLoad("d", m=1600.0, C_r=0.015, rho_air=1.2, C_d=0.4, A=3.0, r=0.312), 20.0 / 0.312, 163.3, 0.05),
        # D10: f0 = 2, nu = 30 mm**2/s, n = 3000 rpm, dm = 40 mm -> 25.71 N mm (load moment off)
        "D10": (BearingDrag("d", oil=oil_with(30e-6), T_oil=T40, f0=2.0, f1=0.0, d_m=0.040), 3000 * math.pi / 30,
                25.71e-3, 0.005e-3),
        # D11: mu = 0.01, dw = 200, ro = 80 mm, ri = 60 mm, h = 0.1 mm, N = 8 -> 7.04 N m (full film: large flow)
        "D11": (WetClutchDrag("d", oil=oil_with(mu / 850.0), T_oil=T40, N=8.0, r_o=0.08, r_i=0.06, h=1e-4, Q=1e-2),
                200.0, 7.04, 0.005),
        # D12: mu = 0.01, r = 20 mm, L = 100 mm, c = 0.1 mm, dw = 200 -> 0.1005 N m
        "D12": (ConcentricShaftDrag("d", oil=oil_with(mu / 850.0), T_oil=T40, r=0.02, L=0.1, c=1e-4), 200.0,
                0.1005, 0.00005),
    }


@pytest.mark.parametrize("key", ["D9", "D10", "D11", "D12"])
def test_d_values_from_the_element_law(key):
    element, w, expected, tol = d_value_cases()[key]
    assert element.torque(w) == pytest.approx(expected, abs=tol)


def test_bearing_low_speed_form_and_load_moment_by_hand():
    """nu*n < 2000: M0 = 160e-7 f0 dm**3 [N mm] (dct_physics.md 5.1): f0 = 2, dm = 40 mm -> 2.048 N mm, for any
    speed in that range; M1 = f1 P1 dm: 0.001 * 500 N * 0.04 m = 0.02 N m."""
    oil = oil_with(30e-6)
    e = BearingDrag("b", oil=oil, T_oil=T40, f0=2.0, f1=0.0, d_m=0.040, w_small=1e-6)
    for n_rpm in (5.0, 20.0, 60.0):                       # nu*n = 150 ... 1800
        assert e.torque(n_rpm * math.pi / 30) == pytest.approx(2.048e-3, rel=1e-9)
    e1 = BearingDrag("b", oil=oil, T_oil=T40, f0=2.0, f1=0.001, P1=500.0, d_m=0.040, w_small=1e-6)
    w = 3000 * math.pi / 30
    assert e1.torque(w) - e.torque(w) == pytest.approx(0.02, rel=1e-9)


def test_d9_force_and_d11_is_full_film():
    cases = d_value_cases()
    road, w, _, _ = cases["D9"]
    assert road.torque(w) / 0.312 == pytest.approx(523.4, abs=0.05)          # F = 523.4 N
    clutch, w, _, _ = cases["D11"]
    assert clutch.critical_slip() > 200.0                                    # the film fills every gap


@pytest.mark.parametrize("key", ["D9", "D10", "D11", "D12"])
def test_d_values_from_the_compiled_model(key):
    element, w, expected, tol = d_value_cases()[key]
    cm = ac.compile_model(spin_model(element, J=1e4), cache=False)
    x0 = {"d.w_rel": w} if isinstance(element, PartialDragBetweenFlanges) else {"j.w": w}
    res = ac.simulate(cm, t_end=1e-6, x0=x0, n_points=2)
    assert res["d.tau"][0] == pytest.approx(expected, abs=tol)
    assert res["d.loss_power"][0] == pytest.approx(expected * w, abs=tol * w)


# -- the viscosity law -----------------------------------------------------------------------------------------
def test_walther_law_against_the_published_astm_d341_example():
    """Worked ASTM D341 example (the 'Viscosity vs Temperature Calculator' sheet, scribd document 361017004):
    32 cSt at 40 degC and 5.4 cSt at 100 degC with T = t + 273 give A = 9.5259, B = 3.7449 and 8.5 cSt at 80 degC."""
    A, B = walther_constants(32.0, 313.0, 5.4, 373.0)
    assert A == pytest.approx(9.5259, abs=5e-5)
    assert B == pytest.approx(3.7449, abs=5e-5)
    oil = Oil(nu_1=32e-6, T_1=313.0, nu_2=5.4e-6, T_2=373.0, rho_ref=850.0)
    assert round(oil.nu(353.0) * 1e6, 1) == 8.5


def test_oil_record_passes_its_points_and_is_straight_on_the_walther_chart():
    oil = DEFAULT_OIL
    assert oil.nu(oil.T_1) == pytest.approx(oil.nu_1, rel=1e-12)
    assert oil.nu(oil.T_2) == pytest.approx(oil.nu_2, rel=1e-12)
    T = np.array([290.0, 330.0, 370.0, 410.0])
    y = np.log10(np.log10(np.array([oil.nu(x) for x in T]) * 1e6 + 0.7))
    slopes = np.diff(y) / np.diff(np.log10(T))
    assert np.allclose(slopes, -oil.walther_B, rtol=1e-9)
    assert oil.rho(oil.T_rho + 100.0) == pytest.approx(oil.rho_ref * (1 - 100.0 * oil.alpha))
    assert oil.mu(350.0) == pytest.approx(oil.rho(350.0) * oil.nu(350.0))


# -- sign, oddness, dissipation ---------------------------------------------------------------------------------
@pytest.mark.parametrize("key", list(ELEMENTS))
def test_torque_opposes_relative_speed_and_is_odd(key):
    e = ELEMENTS[key]("d")
    assert e.torque(0.0) == 0.0
    for w in SPEEDS:
        tau = e.torque(w)
        assert tau * w > 0, (w, tau)                         # the connected bodies are slowed: P = tau*w > 0
        assert e.torque(-w) == pytest.approx(-tau, rel=1e-12)


@pytest.mark.parametrize("key", list(ELEMENTS))
def test_energy_balance_of_a_spinning_inertia(key):
    cm, J = compiled_spin(key)
    w0 = 600.0 if key != "road" else 40.0
    state = "d.w_rel" if key in ("clutch", "concentric") else "j.w"
    res = ac.simulate(cm, t_end=0.5, x0={state: w0, "d.E_loss": 0.0}, rtol=1e-10, atol=1e-10, n_points=201)
    w = res[state]
    kinetic_lost = 0.5 * J * (w0 ** 2 - w ** 2)
    assert w[-1] < w0 and np.all(np.diff(w) < 0)                     # drag only slows the body
    assert np.all(res["d.loss_power"] >= 0)
    assert np.allclose(res["d.loss_power"], res["d.tau"] * res["d.w_rel"], rtol=1e-12, atol=1e-12)
    assert np.allclose(res["d.E_loss"], kinetic_lost, rtol=1e-6, atol=1e-9 * 0.5 * J * w0 ** 2)
    assert kinetic_lost[-1] > 1e-3 * 0.5 * J * w0 ** 2                # a real deceleration was tested


def test_negative_speed_energy_balance_of_the_bearing():
    cm, J = compiled_spin("bearing")
    res = ac.simulate(cm, t_end=2.0, x0={"j.w": -30.0, "d.E_loss": 0.0}, rtol=1e-10, atol=1e-10, n_points=101)
    assert np.all(res["d.loss_power"] >= 0)
    assert res["d.E_loss"][-1] == pytest.approx(0.5 * J * (30.0 ** 2 - res["j.w"][-1] ** 2), rel=1e-6)


@pytest.mark.parametrize("layout", ["support", "two_flanges"])
def test_relative_drag_between_two_free_inertias_conserves_momentum(layout):
    """Drag between two spinning bodies (a needle bearing with use_support=True; an open clutch): the torques are
    equal and opposite, so J1*w1 + J2*w2 stays constant, and the kinetic energy lost is the energy dissipated."""
    J1, J2 = 0.02, 0.05
    e = (BearingDrag("d", use_support=True) if layout == "support" else WetClutchDrag("d"))
    m = ac.Model(f"two_bodies_{layout}")
    a = m.add(Inertia("a", J=J1))
    b = m.add(Inertia("b", J=J2))
    d = m.add(metered(e))
    if layout == "support":
        m.connect(a.flange_b, d.support)
        m.connect(d.flange, b.flange_a)
    else:
        m.connect(a.flange_b, d.flange_a)
        m.connect(d.flange_b, b.flange_a)
    cm = ac.compile_model(m, cache=False)
    res = ac.simulate(cm, t_end=0.5, x0={"a.w": 300.0, "b.w": -100.0, "d.E_loss": 0.0}, rtol=1e-10, atol=1e-10,
                      n_points=101)
    L = J1 * res["a.w"] + J2 * res["b.w"]
    assert np.allclose(L, J1 * 300.0 - J2 * 100.0, rtol=1e-9)
    assert np.allclose(res["d.w_rel"], res["b.w"] - res["a.w"], rtol=1e-9)
    E = 0.5 * J1 * res["a.w"] ** 2 + 0.5 * J2 * res["b.w"] ** 2
    assert np.allclose(res["d.E_loss"], E[0] - E, rtol=1e-6, atol=1e-8 * E[0])
    assert E[0] - E[-1] > 1e-3 * E[0]


def test_petroff_element_decays_exponentially():
    """J dw/dt = -c w with c = 2 pi mu r**3 L / clearance: w = w0 exp(-c t / J) (closed form)."""
    cm, J = compiled_spin("concentric")
    e = ConcentricShaftDrag("d")
    mu = DEFAULT_OIL.mu(e.value("T_oil"))
    c = 2 * math.pi * mu * e.value("r") ** 3 * e.value("L") / e.value("c")
    res = ac.simulate(cm, t_end=0.5, x0={"d.w_rel": 100.0}, rtol=1e-10, atol=1e-12, n_points=51)
    assert np.allclose(res["d.w_rel"], 100.0 * np.exp(-c * res.t / J), rtol=1e-7)


# -- linearised damping -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", list(ELEMENTS))
def test_linearised_damping_equals_finite_difference(key):
    e = ELEMENTS[key]("d")
    for w in SPEEDS + (0.0,):
        c = e.damping(w)
        h = 1e-5 * max(1.0, abs(w)) if abs(w) > 1 else 1e-6
        fd = (e.torque(w + h) - e.torque(w - h)) / (2 * h)
        assert c == pytest.approx(fd, rel=1e-5, abs=1e-9), (w, c, fd)


def test_damping_table_and_compiled_linearisation_agree():
    """For an inertia J on a grounded drag, the compiled model's A[w, w] is -c/J (acausal's own linearize)."""
    for key in ("bearing", "mesh", "churning", "clutch", "concentric"):
        cm, J = compiled_spin(key)
        state = "d.w_rel" if key in ("clutch", "concentric") else "j.w"
        res = ac.simulate(cm, t_end=1e-6, x0={state: 120.0}, n_points=2)
        lin = ac.linearize(cm, op=res.at(0.0))
        i = lin.state_names.index(state)
        table = damping_table([ELEMENTS[key]("d")], {"d": res[state][0]})
        assert -lin.A[i, i] * J == pytest.approx(table.loc["d", "c_tangent"], rel=1e-7), key


def test_damping_table_columns_and_secant():
    elems = [BearingDrag("b"), WetClutchDrag("c"), RoadLoad("r")]
    t = damping_table(elems, {"b": 300.0, "c": 0.0, "r": 50.0}, T_oil=333.15)
    assert list(t.index) == ["b", "c", "r"]
    assert t.loc["b", "T_oil"] == 333.15 and math.isnan(t.loc["r", "T_oil"])
    assert t.loc["b", "tau"] == pytest.approx(elems[0].torque(300.0, T_oil=333.15))
    assert t.loc["b", "c_secant"] == pytest.approx(t.loc["b", "tau"] / 300.0)
    assert math.isnan(t.loc["c", "c_secant"]) and t.loc["c", "tau"] == 0.0
    # full-film clutch at zero slip: c = N pi mu (ro**4 - ri**4) / (2 h) (the linear law of D11)
    c = elems[1]
    mu = DEFAULT_OIL.mu(333.15)
    c_ff = c.value("N") * math.pi * mu * (c.value("r_o") ** 4 - c.value("r_i") ** 4) / (2 * c.value("h"))
    assert t.loc["c", "c_tangent"] == pytest.approx(c_ff, rel=1e-9)


def test_damping_by_state_and_model_lookup():
    m = ac.Model("two")
    j = m.add(Inertia("j", J=0.1))
    b = m.add(BearingDrag("b"))
    s = m.add(ConcentricShaftDrag("s"))
    f = m.add(Fixed("f"))
    m.connect(j.flange_a, b.flange)
    m.connect(f.flange, s.flange_a)
    m.connect(s.flange_b, j.flange_b)
    states = {"slow": {"b": 10.0, "s": 10.0}, "fast": {"b": 300.0, "s": 300.0}}
    t = damping_by_state(m, states, T_oil=350.0)
    assert t.index.names == ["state", "element"]
    assert t.loc[("fast", "s"), "c_tangent"] == pytest.approx(t.loc[("slow", "s"), "c_tangent"])   # linear law
    assert t.loc[("fast", "b"), "tau"] == pytest.approx(b.torque(300.0, T_oil=350.0))
    with pytest.raises(ModelError, match="no speed for s"):
        damping_table(m, {"b": 1.0})
    with pytest.raises(ModelError, match="nope"):
        damping_by_state(m, states, params={"nope": {}})


def test_ohlendorf_loss_factor_by_hand():
    # z1 = 20, u = 2, eps_1 = eps_2 = 0.8, spur: pi * 3 / 40 * (1 - 1.6 + 0.64 + 0.64) = 0.160221...
    assert ohlendorf_loss_factor(20, 2.0, 0.8, 0.8) == pytest.approx(math.pi * 3 / 40 * 0.68, rel=1e-12)
    with pytest.raises(ParameterError):
        ohlendorf_loss_factor(20, 0.5, 0.8, 0.8)


def test_mesh_friction_coefficient_trends():
    """ISO/TR 14179-2 form: more load -> higher coefficient; more speed or viscosity -> lower (Benedict-Kelley)."""
    e = GearMeshFriction("g")

    def mu_m(w=200.0, T_oil=353.15, T_load=5.0):
        return e.torque(w, T_oil=T_oil, T_load=T_load) / (e.value("H_V") * T_load)

    assert mu_m(T_load=50.0) > mu_m(T_load=5.0)
    assert mu_m(w=400.0) < mu_m(w=200.0)
    assert mu_m(T_oil=320.0) < mu_m(T_oil=380.0)
    assert 0.01 < mu_m() < 0.1                                      # oil-lubricated steel gears (E3, E4 bands)


def test_wet_clutch_drag_peaks_at_critical_slip_then_falls():
    c = WetClutchDrag("c")
    wc = c.critical_slip()
    below = [c.torque(x * wc) for x in (0.25, 0.5, 0.99)]
    above = [c.torque(x * wc) for x in (1.01, 2.0, 4.0, 8.0)]
    assert below == sorted(below) and above == sorted(above, reverse=True)
    assert c.torque(wc) >= max(below + above)
    assert c.damping(2 * wc) < 0 < c.damping(0.5 * wc)
    assert c.torque(8 * wc) > 0                                      # falls, never reverses


# -- one oil temperature for every element, at run time ------------------------------------------------------
def test_temperature_is_a_runtime_parameter_moving_every_element():
    m = ac.Model("two_drags")
    j = m.add(Inertia("j", J=1e3))
    b = m.add(BearingDrag("b"))
    c = m.add(WetClutchDrag("c"))
    f = m.add(Fixed("f"))
    m.connect(j.flange_a, b.flange)
    m.connect(f.flange, c.flange_a)
    m.connect(c.flange_b, j.flange_b)
    cm = ac.compile_model(m, cache=False)
    taus = {}
    for T in (313.15, 373.15):
        res = ac.simulate(cm, t_end=1e-6, x0={"c.w_rel": 100.0}, params={"b.T_oil": T, "c.T_oil": T}, n_points=2)
        assert res["b.tau"][0] == pytest.approx(b.torque(100.0, T_oil=T), rel=1e-9)
        assert res["c.tau"][0] == pytest.approx(c.torque(100.0, T_oil=T), rel=1e-9)
        assert res["c.mu_oil"][0] == pytest.approx(DEFAULT_OIL.mu(T), rel=1e-12)
        taus[T] = (res["b.tau"][0], res["c.tau"][0])
    assert taus[373.15][0] < taus[313.15][0] and taus[373.15][1] < taus[313.15][1]   # thinner oil, less drag


def test_damping_table_from_a_simulation_result():
    """The operating point read from a run: each element's w_rel at t and that run's parameter overrides."""
    m = ac.Model("run")
    j = m.add(Inertia("j", J=0.01))
    b = m.add(BearingDrag("b"))
    c = m.add(WetClutchDrag("c"))
    f = m.add(Fixed("f"))
    m.connect(j.flange_a, b.flange)
    m.connect(f.flange, c.flange_a)
    m.connect(c.flange_b, j.flange_b)
    cm = ac.compile_model(m, cache=False)
    res = ac.simulate(cm, t_end=0.2, x0={"c.w_rel": 400.0}, params={"c.T_oil": 330.0}, rtol=1e-9, atol=1e-9,
                      n_points=201)
    table = damping_table(m, res, t=0.1)
    w = res["c.w_rel"][100]
    assert res.t[100] == pytest.approx(0.1)
    assert table.loc["c", "w_rel"] == pytest.approx(w, rel=1e-12)
    assert table.loc["c", "T_oil"] == 330.0 and table.loc["b", "T_oil"] == b.value("T_oil")
    assert table.loc["c", "c_tangent"] == pytest.approx(c.damping(w, T_oil=330.0), rel=1e-12)
    assert table.loc["c", "tau"] == pytest.approx(res["c.tau"][100], rel=1e-9)
    with pytest.raises(ModelError, match="needs the time"):
        damping_table(m, res)


# -- errors ------------------------------------------------------------------------------------------------------
def test_parameter_errors_name_component_and_parameter():
    with pytest.raises(ParameterError, match=r"WetClutchDrag 'c'.*\n.*c\.r_i"):
        WetClutchDrag("c", r_o=0.1, r_i=0.12)
    with pytest.raises(ParameterError, match=r"b\.d_m"):
        BearingDrag("b", d_m=-0.01)
    with pytest.raises(ParameterError, match="Hint"):
        GearChurning("g", R_p=0.05, h=0.2)
    with pytest.raises(ParameterError, match="oil must be an Oil record"):
        ConcentricShaftDrag("s", oil="ATF")
    with pytest.raises(ParameterError, match="T_1"):
        Oil(nu_1=30e-6, T_1=373.15, nu_2=6e-6, T_2=313.15, rho_ref=850.0)
    with pytest.raises(ParameterError, match="falls with temperature"):
        Oil(nu_1=6e-6, T_1=313.15, nu_2=30e-6, T_2=373.15, rho_ref=850.0)
    with pytest.raises(ModelError, match="no parameter"):
        BearingDrag("b").torque(1.0, T_wrong=3.0)


@pytest.mark.parametrize("T_oil", [120.0, 20.0, 233.0, 434.0])
def test_an_oil_temperature_outside_the_fitted_range_is_refused_with_its_unit(T_oil):
    """T_oil in degC (120, 20) or outside -40..160 degC is refused when the element is made and when it is
    given at run time: the Walther law extrapolated to 120 K gives 1e34 mm**2/s, a run that does not end."""
    with pytest.raises(ParameterError, match=rf"b\.T_oil = {T_oil:g} K violates T_oil"):
        BearingDrag("b", T_oil=T_oil)
    m = ac.Model("oil")
    j = m.add(Inertia("j", J=0.01))
    b = m.add(BearingDrag("b"))
    m.connect(j.flange_a, b.flange)
    cm = ac.compile_model(m, cache=False)
    with pytest.raises(ParameterError, match=rf"b\.T_oil = {T_oil:g} K violates(.|\n)*Hint: .*temperatures in K"):
        ac.simulate(cm, t_end=0.01, params={"b.T_oil": T_oil})
    for edge in (233.15, 433.15):                   # the range's ends are accepted
        ac.simulate(cm, t_end=0.01, params={"b.T_oil": edge})
