"""Linearised drag in the modal models (thesis 5.5.1): acausal.models.powertrain_drag on the 15-DOF model and the
reflected drag of the 4-DOF model (dct_powertrain_4dof.drag_damping).

Checked against: central finite differences of each element's torque at the operating point (not the symbolic
derivative damping_table uses) and Petroff's closed form for the nested shafts; the body map against the
15-DOF model's own rigid-body motion (kinematic ratios of the inertias) and the hand-derived state speeds;
first-order perturbation theory (added damping moves the decay, not the natural frequency; positive added damping
cannot lower a mode's damping ratio, a negative tangent can); the 4-DOF reflection by hand (w_i = f_i w_B adds
f_i**2 c) and by the dissipation function (the 15-DOF dampers and the reflected 4-DOF dampers dissipate the same
power at every rigid 4-DOF motion); nonlinear drag opposes slip and dissipates.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.library.drag import DEFAULT_OIL
from acausal.models import dct_powertrain_4dof as d4
from acausal.models import dct_powertrain_15dof as d15
from acausal.models import powertrain_drag as pdg
from acausal.models.params.drag import (PLACEHOLDER_DRAG, body_speeds, damping_per_body, damping_tables,
                                        state_operating_point)
from acausal.models.params.transmission import TRANSMISSION as TR

STATE = "3rd_c1_sync2_4th"
W_E = PLACEHOLDER_DRAG.engine_speed
_CACHE = {}


def modal(state=STATE, damping="tangent", T_oil=None):
    key = (state, damping, T_oil)
    if key not in _CACHE:
        _CACHE[key] = pdg.modal_with_drag(state, damping=damping, T_oil=T_oil)
    return _CACHE[key]


# -- the linearised damping ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("state", d15.STATES)
def test_damping_is_the_derivative_of_the_drag_torque(state):
    """Every added damper's d equals the central finite difference of its element's torque at the operating point
    (the loaded meshes at their loads), and the dampers in the model carry these values."""
    m = d15.model(state=state, drag=False)
    table = pdg.add_drag(m, state)
    speeds, loads = state_operating_point(state)
    elements = PLACEHOLDER_DRAG.elements()
    assert set(table.index) == set(elements)
    for name, row in table.iterrows():
        if not row["added"]:
            assert f"drag_{name}" not in m.components
            continue
        e, over = elements[name], loads.get(name, {})
        w = speeds[name]
        assert row["w_rel"] == w
        h = 1e-4 * max(1.0, abs(w))
        fd = (e.torque(w + h, **over) - e.torque(w - h, **over)) / (2 * h)
        assert row["d"] == pytest.approx(fd, rel=1e-5, abs=1e-12), name
        assert row["c_secant"] == pytest.approx(e.torque(w, **over) / w, rel=1e-12)
        assert m.components[f"drag_{name}"].value("d") == row["d"]


def test_concentric_shaft_damping_is_petroff():
    """c = 2 pi mu r**3 L / c_gap (D12's law, linear: tangent = secant)."""
    s = PLACEHOLDER_DRAG.concentric[0]
    row = pdg.drag_table(STATE).loc["concentric_shafts"]
    c = 2 * math.pi * DEFAULT_OIL.mu(PLACEHOLDER_DRAG.T_oil) * s.r ** 3 * s.L / s.c
    assert row["d"] == pytest.approx(c, rel=1e-9) == row["c_secant"]
    assert row["component"] == "pinions2" and row["against_component"] == "pinions1"


@pytest.mark.parametrize("state", d15.STATES)
def test_body_map_follows_the_15dof_topology(state):
    """The inertias the drag acts on turn, in the model's own rigid-body motion, at the ratios of the drag record's
    hand-derived state speeds (body_speeds): input_odd at pinions1, output1 at pinion1, each gear at its own..."""
    plain = modal(state)[0]
    ratio = dict(zip(plain.coordinates, plain.ratios))
    sp = body_speeds(state, engine_speed=W_E)
    for body, comp in pdg.BODY_MAP_15DOF.items():
        if comp is not None:
            assert ratio[comp] == pytest.approx(sp[body] / W_E, rel=1e-9), (body, comp)


# -- the modes with drag -----------------------------------------------------------------------------------------------
def test_drag_changes_the_decay_not_the_frequencies():
    """Damping enters the eigenvalues at first order in their real part only: every mode keeps its natural
    frequency (to 0.01 %) and its shape (MAC > 0.999); the report lists the damping ratios and decay ratios."""
    plain, drag, table, cmp = modal()
    assert len(cmp.rows) == len(plain.flexible)
    for r in cmp.rows:
        f0, f1 = r["f_hz"]
        assert abs(f1 - f0) < 1e-4 * f0
        assert r["mac"][1] > 0.999
    # the undamped problem (K, M) is untouched by dampers
    assert np.allclose(np.sort(plain.undamped.frequencies_hz), np.sort(drag.undamped.frequencies_hz), rtol=1e-9)
    md = pdg.comparison_markdown(cmp)
    assert "decay ratio drag" in md and md.count("\n") == len(cmp.rows) + 1


def test_negative_tangent_lowers_damping_and_the_secant_option_cannot():
    """At 80 degC the open clutch slips above its critical slip: its tangent damping is negative and reported;
    the modes that twist it (hub2 against the drum) lose damping, and the sum of the eigenvalues' real parts,
    trace(A) = -trace(M^-1 C), rises. The secant option (tau/w_rel >= 0) adds positive semi-definite damping:
    trace(A) falls, and no mode loses more than the small non-proportional coupling (|dzeta| < 1e-4, against
    the 1e-3 the negative clutch tangent takes)."""
    plain, drag, table, cmp = modal()
    assert table.loc["clutch2_drag", "negative"] and table.loc["clutch2_drag", "d"] < 0
    assert list(table.index[table["negative"]]) == list(table.index[table["added"] & (table["c_tangent"] < 0)])
    hub2_modes = [r for r in cmp.rows if plain[r["index"][0]].kinetic.get("hub2", 0.0) > 0.2]
    assert len(hub2_modes) >= 1 and all(r["zeta"][1] - r["zeta"][0] < -5e-4 for r in hub2_modes)
    assert np.sum(drag.eigenvalues.real) > np.sum(plain.eigenvalues.real)
    _, sec_ma, sec, cmp_s = modal(damping="secant")
    assert (sec.loc[sec["added"], "d"] > 0).all() and not sec["negative"].any()
    assert np.sum(sec_ma.eigenvalues.real) < np.sum(plain.eigenvalues.real)
    assert min(r["zeta"][1] - r["zeta"][0] for r in cmp_s.rows) > -1e-4
    assert all(r["zeta"][1] - r["zeta"][0] > 5e-4 for r in cmp_s.rows
               if plain[r["index"][0]].kinetic.get("hub2", 0.0) > 0.2)
    # cold oil: the clutch slips below its critical slip (full film), its tangent is positive
    cold = pdg.drag_table(STATE, T_oil=313.15)
    assert cold.loc["clutch2_drag", "d"] > 0 and not cold.loc["clutch2_drag", "negative"]


def test_report_lists_the_drag_table(tmp_path):
    paths = pdg.report(tmp_path, [STATE])
    text = paths[0].read_text()
    assert "## Drag elements: equivalent viscous damping" in text and "NEGATIVE" in text
    assert text.count("| clutch2_drag | WetClutchDrag | hub2 | clutch_drum |") == 1
    assert "left out (rigid connection in this state)" in text
    assert "## The 4-DOF model of this state with the reflected drag" in text
    assert text.count("| clutch2_drag | hub2 | drum | ") == 1


# -- nonlinear drag in the 15-DOF model ----------------------------------------------------------------------------
def test_nonlinear_drag_is_wired_by_the_record():
    """linearised=False adds every element of the record (the locked ones too: in a simulation the clutch may slip)
    at its body, the loaded meshes at the state's loads, the oil temperature as each element's parameter."""
    m = d15.model(state=STATE, drag=False)
    table = pdg.add_drag(m, STATE, linearised=False, T_oil=333.15)
    _, loads = state_operating_point(STATE)
    for name in PLACEHOLDER_DRAG.specs():
        e = m.components[f"drag_{name}"]
        assert e.value("T_oil") == 333.15
        if name in loads:
            assert e.value("T_load") == loads[name]["T_load"]
    assert loads["mesh3"]["T_load"] == TR.engine_torque
    assert m.components["drag_needle_gear1"].use_support
    assert len(pdg.drag_components(table)) < len(PLACEHOLDER_DRAG.specs())      # the linearised form skips locks


def test_nonlinear_drag_opposes_slip_and_dissipates():
    """The nonlinear elements in the 15-DOF model, the powertrain spun up from rest by the engine torque: every
    element's torque has the sign of its relative speed and it dissipates power; the run-time T_oil sets the
    viscosity (the nested shafts against Petroff's law at each temperature). How the record wires the elements
    into the model is test_nonlinear_drag_is_wired_by_the_record."""
    m = d15.model(state=STATE, drag=False)
    names = pdg.drag_components(pdg.add_drag(m, STATE, linearised=False).assign(added=True))
    cm = ac.compile_model(m)
    res = {T: ac.simulate(cm, 0.3, params={f"{n}.T_oil": T for n in names}, rtol=1e-6, method="BDF",
                          max_step=2e-3) for T in (313.15, 353.15)}
    r = res[353.15]
    for n in names:
        w, tau, p = r[f"{n}.w_rel"], r[f"{n}.tau"], r[f"{n}.loss_power"]
        assert np.min(p) >= -1e-12, n
        big = np.abs(w) > 0.05
        assert np.all(np.sign(tau[big]) == np.sign(w[big])), n
    assert sum(float(np.trapezoid(r[f"{n}.loss_power"], r.t)) for n in names) > 0
    # the nested shafts' oil shear in the run is Petroff's law at the run-time temperature (D12)
    s = PLACEHOLDER_DRAG.concentric[0]
    for T, rT in res.items():
        w, tau = rT["drag_concentric_shafts.w_rel"], rT["drag_concentric_shafts.tau"]
        big = np.abs(w) > 0.05
        assert big.any()
        c = 2 * math.pi * DEFAULT_OIL.mu(T) * s.r ** 3 * s.L / s.c
        assert np.allclose(tau[big] / w[big], c, rtol=1e-9)


# -- the 4-DOF model: the drag reflected ------------------------------------------------------------------------------
def test_4dof_reflected_damping_by_hand():
    """Each 4-DOF body takes the 15-DOF per-body damping (damping_per_body) reflected by hand with the squared speed
    ratios: hub1 = input_odd + gear1 churning / r1**2 + the free odd gears' needles (1/r_g - 1/r3)**2, hub2 likewise
    with 4th, output = both output shafts + carrier / fd**2; the open clutch and the nested shafts stay dampers
    between two bodies."""
    gb = TR.gearbox
    r = {g: gb.ratio(g) for g in range(1, 7)}
    fd = gb.final_drive
    pb = damping_per_body(damping_tables([STATE])).droplevel("state")["c_tangent"]
    expect = {
        ("hub1", None): pb[("input_odd", "housing")] + pb[("gear1", "housing")] / r[1] ** 2
        + pb[("gear1", "output1")] * (1 / r[1] - 1 / r[3]) ** 2 + pb[("gear5", "output1")] * (1 / r[5] - 1 / r[3]) ** 2,
        ("hub2", None): pb[("input_even", "housing")] + pb[("gear2", "output2")] * (1 / r[2] - 1 / r[4]) ** 2
        + pb[("gear6", "output2")] * (1 / r[6] - 1 / r[4]) ** 2,
        ("output", None): pb[("output1", "housing")] + pb[("output2", "housing")]
        + pb[("carrier", "housing")] / fd ** 2,
        ("hub2", "clutch_drum"): pb[("hub2", "drum")],
        ("pinions2", "pinions1"): pb[("input_even", "input_odd")],
    }
    t = d4.drag_damping(d4.REDUCED_4DOF, 1)
    got = {}
    for _, row in t.iterrows():
        key = (row["body4"], row["against4"] if isinstance(row["against4"], str) else None)
        got[key] = got.get(key, 0.0) + row["d4"]
    expect[("hub2", "hub1")] = expect.pop(("pinions2", "pinions1"))
    assert set(got) == set(expect)
    for k, v in expect.items():
        assert got[k] == pytest.approx(v, rel=1e-9), k


@pytest.mark.parametrize("w_drum, w_out", [(W_E, W_E / 1.43), (250.0, 120.0)])
def test_4dof_drag_dissipates_as_the_15dof_drag(w_drum, w_out):
    """Rayleigh's dissipation function: at a rigid 4-DOF motion (drum w_drum, gearbox at output speed w_out; the
    first is the locked 3rd gear, the second a slipping clutch 1), the 15-DOF dampers at the 15-DOF speeds of that
    motion (by hand: hubs at r3, r4 x w_out, free gears at hub / r_g, carrier at w_out / fd) dissipate what the
    reflected 4-DOF dampers do at the 4-DOF speeds."""
    gb = TR.gearbox
    r = {g: gb.ratio(g) for g in range(1, 7)}
    sp = {"drum": w_drum, "hub1": r[3] * w_out, "input_odd": r[3] * w_out, "hub2": r[4] * w_out,
          "input_even": r[4] * w_out, "output1": w_out, "output2": w_out, "carrier": w_out / gb.final_drive,
          "housing": 0.0}
    for g in range(1, 7):
        sp[f"gear{g}"] = sp["hub1" if g % 2 else "hub2"] / r[g]
    tab15 = pdg.drag_table(STATE)
    tab15 = tab15[tab15["added"]]
    P15 = sum(row["d"] * (sp[row["body"]] - sp[row["against"]]) ** 2 for _, row in tab15.iterrows())
    sp4 = {"clutch_drum": w_drum, "hub1": r[3] * w_out, "hub2": r[4] * w_out, "output": w_out, None: 0.0}
    t4 = d4.drag_damping(d4.REDUCED_4DOF, 1)
    P4 = sum(row["d4"] * (sp4[row["body4"]] - sp4[row["against4"] if isinstance(row["against4"], str) else None]) ** 2
             for _, row in t4.iterrows())
    assert P4 == pytest.approx(P15, rel=1e-9)
    assert abs(P15) > 0


def test_4dof_model_with_drag():
    """The drag dampers are in the 4-DOF model, its flexible frequencies unchanged to 0.01 %, and bad options are
    typed errors naming the option."""
    base = ac.modal_analysis(ac.linearize(ac.compile_model(d4.model()), modes=d4.modes_of(1)))
    m = d4.model(drag=True)
    t = d4.drag_damping()
    assert all(f"drag_{n}" in m.components and m.components[f"drag_{n}"].value("d") == row["d4"]
               for n, row in t.iterrows())
    drag = ac.modal_analysis(ac.linearize(ac.compile_model(m), modes=d4.modes_of(1)))
    f0 = sorted(e.frequency_hz for e in base.flexible)
    f1 = sorted(e.frequency_hz for e in drag.flexible)
    assert np.allclose(f0, f1, rtol=1e-4)
    with pytest.raises(ac.ModelError, match="drag = 'magic'"):
        d4.model(drag="magic")
    with pytest.raises(ac.ModelError, match="engaged clutch"):
        d4.model(drag=True, engaged=None)


def test_bad_options_are_typed_errors():
    with pytest.raises(ac.ModelError, match="damping = 'chord'"):
        pdg.add_drag(d15.model(state=STATE, drag=False), STATE, damping="chord")
    with pytest.raises(ac.ModelError, match="pinions1.*no such component"):
        pdg.add_drag(ac.Model("empty"), STATE)


# -- the 15-DOF and 4-DOF models take their damping from the drag (issue 14) -------------------------------------------
def _plain_and_default(state, drag=True):
    key = ("default", state, drag)
    if key not in _CACHE:
        out = []
        for dr in (False, drag):
            lin = ac.linearize(ac.compile_model(d15.model(state=state, drag=dr)), modes=d15.modes_of(state))
            out.append(ac.modal_analysis(lin))
        _CACHE[key] = tuple(out)
    return _CACHE[key]


@pytest.mark.parametrize("state, drag", [(STATE, True), ("4th_c2_sync1_3rd", True), (STATE, "secant")])
def test_15dof_default_damping_is_the_structural_plus_the_drag_table(state, drag):
    """dct_powertrain_15dof.model(state) (drag=True by default) = the model without drag plus one damper per added
    row of the drag table, nothing else: (1) the damping matrices differ by sum_e d_e (u_b - u_a)(u_b - u_a)^T
    assembled here on the inertia speeds (W: the no-drag model's speed map); M and K are equal; (2) trace(A) moves
    by -trace(M^-1 C_drag); (3) at the state's rigid-body motion, with the hand-derived body speeds of the drag
    record (body_speeds / engine speed), the model's added damping dissipates sum_e d_e (r_b - r_a)**2 (Rayleigh)."""
    plain, full = _plain_and_default(state, drag)
    table = pdg.drag_table(state, damping="tangent" if drag is True else drag)
    added = table[table["added"]]
    assert set(n for n in d15.model(state=state, drag=drag).components
               if n.startswith("drag_") and n != pdg.HOUSING) == {f"drag_{n}" for n in added.index}
    assert plain.velocity_states == full.velocity_states
    lin = plain.lin
    names = list(lin.state_names)
    pos = [names.index(s) for s in plain.position_states]
    vel = [names.index(s) for s in plain.velocity_states]
    assert np.allclose(np.asarray(lin.A)[pos, vel], 1.0)          # dq/dt = v exactly: C is on v
    pm = lin.physical
    W = pm.speed[:, vel]
    row = {n: i for i, n in enumerate(pm.inertias)}
    C_body = np.zeros((len(pm.inertias),) * 2)
    for _, r in added.iterrows():
        u = np.zeros(len(pm.inertias))
        u[row[r["component"]]] += 1.0
        if isinstance(r["against_component"], str):
            u[row[r["against_component"]]] -= 1.0
        C_body += r["d"] * np.outer(u, u)
    C_drag = W.T @ C_body @ W
    scale = np.max(np.abs(full.C))
    assert np.allclose(full.M, plain.M, rtol=1e-12, atol=1e-14 * np.max(np.abs(plain.M)))
    assert np.allclose(full.K, plain.K, rtol=1e-12, atol=1e-12 * np.max(np.abs(plain.K)))
    assert np.allclose(full.C - plain.C, C_drag, rtol=0, atol=1e-9 * scale)
    assert np.max(np.abs(C_drag)) > 1e-6 * scale                   # the drag is there, not lost in round-off
    dtr = np.trace(np.asarray(full.lin.A)) - np.trace(np.asarray(lin.A))
    assert dtr == pytest.approx(-np.trace(np.linalg.solve(plain.M, C_drag)), rel=1e-7)
    # Rayleigh dissipation at the rigid-body motion, speeds by hand
    sp = body_speeds(state, engine_speed=W_E)
    r_hand = {pdg.BODY_MAP_15DOF[b]: w / W_E for b, w in sp.items() if pdg.BODY_MAP_15DOF.get(b)}
    rigid = np.array([r_hand.get(n, np.nan) for n in pm.inertias])
    known = np.isfinite(rigid)
    v, *_ = np.linalg.lstsq(W[known], rigid[known], rcond=None)
    assert np.allclose(W[known] @ v, rigid[known], atol=1e-9)       # a rigid motion of the model
    P_model = v @ (full.C - plain.C) @ v
    P_hand = sum(r["d"] * (sp[r["body"]] - sp[r["against"]]) ** 2 for _, r in added.iterrows()) / W_E ** 2
    assert P_model == pytest.approx(P_hand, rel=1e-7)


def test_15dof_default_flags_the_negative_tangent():
    """The default (tangent) model keeps the open clutch's negative tangent at 80 degC and flags it; secant and
    drag=False have no negative damper; the structural spring dampers are the record's in every case."""
    t = d15.drag_table(STATE)
    assert t.loc["clutch2_drag", "negative"] and t.loc["clutch2_drag", "d"] < 0
    m = d15.model(state=STATE)
    assert m.components["drag_clutch2_drag"].value("d") == t.loc["clutch2_drag", "d"] < 0
    assert not d15.drag_table(STATE, drag="secant")["negative"].any()
    assert d15.drag_table(STATE, drag=False) is None
    assert not any(n.startswith("drag_") for n in d15.model(state=STATE, drag=False).components)
    for dr in (True, "secant", False):
        mm = d15.model(state=STATE, drag=dr)
        assert mm.components["dmf_spring"].value("d") == TR.dmf.d
        assert mm.components["half_shaft_l"].value("d") == TR.gearbox.d_half_shaft
    # the drag's operating point follows the options
    hot = d15.model(state=STATE, T_oil=373.15, engine_speed=300.0)
    assert hot.components["drag_clutch2_drag"].value("d") == pdg.drag_table(STATE, T_oil=373.15,
                                                                           engine_speed=300.0).loc["clutch2_drag", "d"]


def test_drag_options_are_typed_errors():
    with pytest.raises(ac.ModelError, match="drag = 'viscous'") as info:
        d15.model(state=STATE, drag="viscous")
    assert "secant" in str(info.value.hint)
    with pytest.raises(ac.ModelError, match="already has drag components") as info:
        pdg.add_drag(d15.model(state=STATE), STATE)
    assert "drag=False" in str(info.value.hint)


def test_4dof_default_is_the_reflected_drag():
    """dct_powertrain_4dof.model() defaults to the reflected tangent drag, as the 15-DOF model; drag=False and
    engaged=None (no state to linearise at) give none; engaged=None with the default drag is a typed error."""
    m = d4.model()
    t = d4.drag_damping()
    assert {n for n in m.components if n.startswith("drag_") and n != pdg.HOUSING} == {f"drag_{n}" for n in t.index}
    assert not any(n.startswith("drag_") for n in d4.model(drag=False).components)
    with pytest.raises(ac.ModelError, match="engaged clutch") as info:
        d4.model(engaged=None)
    assert "drag=False" in str(info.value.hint)
    assert not any(n.startswith("drag_") for n in d4.model(engaged=None, drag=False).components)
