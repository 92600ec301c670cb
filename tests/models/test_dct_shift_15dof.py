"""15-DOF shift transients (acausal.models.dct_shift_15dof): energy balance of every run (with the drag
elements' loss power), lock-up speeds, the synchroniser engaged before the clutch hand-over, the synchronising
time against the closed form D7, the linearised transient model against the free-vibration model with the same
drag, the start's drag torques against the elements' own laws, typed errors.

Runs: the combined 3-4 upshift with hydraulic synchroniser actuation and the combined 4-3 power-on downshift
with a prescribed fork force up to shortly after lock-up (0.1 s after its torque phase), both with the drag
record's nonlinear elements (the default); the 3-4 pre-selection alone with a prescribed fork force and the
constant idle-path drag (drag='constant': the constant drag the closed form D7 assumes); the energy balance and
lock-up of three full-length runs (the combined 4-3 with hydraulic actuation, the 3-4 'shift' with both gears
engaged, the 4-3 pre-selection with pressure actuation: there the synchroniser's engagement); the report.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.errors import ModelError, ParameterError
from acausal.models import dct_powertrain_15dof as d15
from acausal.models import dct_shift_15dof as s15
from acausal.models.dct_shift_control import ShiftSettings
from acausal.models.params.drag import PLACEHOLDER_DRAG, locked_elements, state_operating_point
from acausal.models.params.shift_15dof import SHIFT15
from acausal.models.params.synchroniser import ENGAGEMENT, GEOMETRY
from acausal.models.params.transmission import TRANSMISSION as TR

GB = TR.gearbox
SETTINGS = ShiftSettings()
_RUNS = {}


def run(key):
    """The runs of this module, simulated once."""
    if key not in _RUNS:
        if key == "combined_34":
            _RUNS[key] = s15.simulate("combined", "3-4", sync_actuation="hydraulic")
        elif key == "preselect_34_force":
            _RUNS[key] = s15.simulate("preselect", "3-4", sync_actuation="force", drag="constant")
        elif key == "combined_43_reduced":
            # up to 0.1 s after the end of the downshift's torque phase (lock-up is before it)
            t_end = SETTINGS.t_shift + SETTINGS.inertia_phase + SETTINGS.torque_phase + 0.1
            _RUNS[key] = s15.simulate("combined", "4-3", sync_actuation="force", t_end=t_end)
        else:
            raise KeyError(key)
    return _RUNS[key]


def free_side_inertia(gear):
    """Everything on the idle path reflected to the idler gear `gear` [kg m^2], by hand: the gear, the clutch
    hub and input shaft (at the ratio), the other idler gears of that shaft (at ratio gear / ratio other)."""
    r = GB.ratio(gear)
    shaft = GB.J_input_odd if gear % 2 else GB.J_input_even
    others = [g for g in ((1, 3, 5) if gear % 2 else (2, 4, 6)) if g != gear]
    return GB.J_gear + r ** 2 * (TR.clutches.J_hub + shaft) + sum(GB.J_gear * (r / GB.ratio(g)) ** 2 for g in others)


# -- energy balance ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["combined_34", "preselect_34_force", "combined_43_reduced"])
def test_energy_balance(key):
    """engine work + actuator work = stored-energy change + dissipation (every term from the components)."""
    res = run(key)
    eb = s15.energy_balance(res)
    assert eb["engine_work"] > 1e3
    assert eb["dissipated"] > 0 and eb["parts"]["road_load"] > 0
    sync = [k for k in eb["parts"] if k.startswith("sync")]
    assert any(eb["parts"][k] > 1.0 for k in sync)                  # the cone slipped: joules, not nothing
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb


@pytest.mark.parametrize("key", ["combined_34", "combined_43_reduced"])
def test_energy_balance_counts_the_drag(key):
    """With the drag record's nonlinear elements (the default): every element is in the model and dissipates
    (loss_power >= 0 throughout: tau has the sign of w_rel), the balance's drag term is the sum of their loss
    integrals, and it is far larger than the balance's tolerance (leaving it out would break the balance)."""
    res = run(key)
    eb = s15.energy_balance(res)
    names = [f"drag_{n}" for n in PLACEHOLDER_DRAG.specs()]
    assert all(n in res.model.components for n in names) and "idle_drag" not in res.model.components
    for n in names:
        assert np.min(res[f"{n}.loss_power"]) >= -1e-9, n
    assert eb["drag"] == pytest.approx(sum(eb["parts"][n] for n in names), rel=1e-12)
    assert eb["drag"] > 100 * 2e-5 * eb["engine_work"]
    # the open clutch of the idle path slips and drags before the hand-over
    assert eb["parts"]["drag_clutch2_drag" if key == "combined_34" else "drag_clutch1_drag"] > 0.1


def test_start_drag_torques_are_the_element_laws():
    """drag_torques at the start of the 3-4 pre-selection, by hand from the elements' laws at the start speeds:
    the idle (even) path at engine speed carries its input bearings, its meshes at idle load, its gears' needle
    bearings (gear at w_e / r_g against the output shaft at w_e / r_3) and no open-clutch drag (no slip yet); the
    'shift' start has no idle path and the drag power P over the wheel speed is the wheel torque."""
    w_e = 300.0
    r = {g: GB.ratio(g) for g in range(1, 7)}
    w_o = w_e / r[3]
    el = PLACEHOLDER_DRAG.elements()
    T_idle = sum(el[n].torque(w_e) for n in ("brg_input_even_1", "brg_input_even_2", "mesh2", "mesh4", "mesh6"))
    for g in (2, 4, 6):
        w_g = w_e / r[g]
        T_idle += el[f"needle_gear{g}"].torque(w_g - w_o) * w_g / w_e
    T_idle += el["concentric_shafts"].torque(0.0)
    got_idle, _ = s15.drag_torques("preselect", "3-4", w_e)
    assert got_idle == pytest.approx(T_idle, rel=1e-9) and got_idle > 0
    _, loads = state_operating_point("3rd_c1_sync2_4th")
    sp = {"drum": w_e, "hub1": w_e, "hub2": w_o * r[4], "input_odd": w_e, "input_even": w_o * r[4], "output1": w_o,
          "output2": w_o, "carrier": w_o / GB.final_drive, "housing": 0.0}
    for g in range(1, 7):
        sp[f"gear{g}"] = w_o if g in (3, 4) else sp["hub1" if g % 2 else "hub2"] / r[g]
    P = 0.0
    for n, e in el.items():
        b, a = PLACEHOLDER_DRAG.location(n)
        P += e.torque(sp[b] - sp[a], **loads.get(n, {})) * (sp[b] - sp[a])
    T0, T_wheel = s15.drag_torques("shift", "3-4", w_e)
    assert T0 == 0 and T_wheel == pytest.approx(P / sp["carrier"], rel=1e-9)


def test_oil_temperature_is_a_run_time_parameter():
    """simulate(..., T_oil=...) sets every drag element's oil temperature at run time (one compiled model): at the
    start the odd input shaft's bearing turns at engine speed against the housing and dissipates its own law's
    torque at that temperature times the speed (cold oil: more)."""
    el = PLACEHOLDER_DRAG.elements()["brg_input_odd_1"]
    loss = {}
    for T in (313.15, 373.15):
        res = s15.simulate("combined", "3-4", sync_actuation="hydraulic", T_oil=T, t_end=2e-3)  # combined_34's model
        assert res.model.components["drag_brg_input_odd_1"].value("T_oil") == PLACEHOLDER_DRAG.T_oil
        w = res["drag_brg_input_odd_1.w_rel"][0]
        assert w == pytest.approx(res["engine.w"][0], rel=1e-9)
        loss[T] = res["drag_brg_input_odd_1.loss_power"][0]
        assert loss[T] == pytest.approx(el.torque(w, T_oil=T) * w, rel=1e-9)
    assert loss[313.15] > 1.2 * loss[373.15]


def test_energy_terms_are_the_components():
    """The cone energy of the pre-selection equals the cone's own loss integral, and the clutch terms are the
    clutches' loss integrals (the balance does not hide a term in another)."""
    res = run("combined_34")
    eb = s15.energy_balance(res)
    t = res.t
    cone = np.sum(np.diff(t) * 0.5 * (res["sync2.loss_power"][1:] + res["sync2.loss_power"][:-1]))
    assert eb["parts"]["sync2"] == pytest.approx(cone + res["sync2.E_impact"][-1] - res["sync2.E_impact"][0])
    q = s15.metrics(res, "3-4")
    assert eb["parts"]["clutch2"] == pytest.approx(q.clutch_energy["clutch2"], rel=1e-6)


# -- synchroniser before the hand-over, lock-up speeds ----------------------------------------------------------
@pytest.mark.parametrize("key, shift", [("combined_34", "3-4"), ("combined_43_reduced", "4-3")])
def test_synchroniser_engaged_before_the_handover(key, shift):
    res = run(key)
    a, b = (int(x) for x in shift.split("-"))
    k = 1 if b % 2 else 2
    ev = s15.sync_events(res, k)
    order = ["synchronising", "unblocking", "second_free_fly", "indexing", "meshing", "engaged"]
    assert list(ev)[:6] == order
    assert SHIFT15.t_preselect < ev["synchronising"] < ev["engaged"] < SETTINGS.t_shift
    # no clutch event (breakaway, slip) before the hand-over starts
    clutch_events = [e.t for e in res.events if e.component.startswith("clutch") and e.to_mode != "free"
                     and e.t > 1e-9]
    assert min(clutch_events) > ev["engaged"]
    # engaged path: input shaft (pinions) turns at ratio x its synchroniser hub; before: far from it
    t = res.t
    r = GB.ratio(b)
    mismatch = res[f"pinions{k}.w"] - r * res[f"sync_hub{k}.w"]
    assert abs(mismatch[0]) > 20.0
    after = (t > ev["engaged"] + 0.02) & (t < SETTINGS.t_shift)
    assert np.max(np.abs(mismatch[after])) < 1e-3 * np.max(res[f"pinions{k}.w"][after])


@pytest.mark.parametrize("key, shift", [("combined_34", "3-4"), ("combined_43_reduced", "4-3")])
def test_lockup_speeds(key, shift):
    """After lock-up: on-coming clutch stuck (hub = drum), engine, drum and hub at output speed x ratio."""
    res = run(key)
    a, b = (int(x) for x in shift.split("-"))
    k_on, k_off = (1, 2) if b % 2 else (2, 1)
    q = s15.metrics(res, shift)
    assert np.isfinite(q.t_lockup) and q.t_lockup < res.t[-1] - 0.05
    t = res.t
    late = t > q.t_lockup + 0.05
    w_out = res[f"sync_hub{k_on}.w"][late]
    hub = res[f"hub{k_on}.w"][late]
    assert np.allclose(hub, res["clutch_drum.w"][late], rtol=0, atol=1e-9 * np.max(hub))
    assert np.max(np.abs(hub - GB.ratio(b) * w_out)) < 2e-3 * np.max(hub)
    assert np.max(np.abs(res["engine.w"][late] - GB.ratio(b) * w_out)) < 5e-3 * np.max(hub)
    # the wheels: output speed = final drive x vehicle speed (wheel axis)
    assert np.max(np.abs(w_out - GB.final_drive * res["vehicle.w"][late])) < 5e-3 * np.max(w_out)
    # the off-going clutch is open and slips at the old ratio
    assert res.modes[f"clutch{k_off}"][-1] == "free"
    assert abs(res[f"hub{k_off}.w"][-1] - GB.ratio(a) * res[f"sync_hub{k_off}.w"][-1]) < 2e-3 * hub[-1]


def test_preselection_synchronising_time_closed_form():
    """D7 with the 15-DOF idle path: t_sync = J_free |dw| / (T_C + T_drag) with T_C = mu F_ax r / sin(alpha),
    F_ax = F_max - detent force at the ring, the drag at the gear T_d r_b helping (upshift: the gear is faster
    than the hub). The idle path is not rigid: the cone torque step sets the gear side (pinions, idler gears)
    against the clutch hub oscillating on the input shaft, a two-mass system whose gear-side speed swings
    by T_C (1/J_1 - 1/J_free) / omega around the rigid deceleration, and the synchroniser hub swings on its
    output shaft by T_C / (J_sh omega_sh); the slip reaches zero earlier by up to the sum of the swings /
    deceleration (1.6 ms here; measured 0.6 ms; the hub's mean acceleration, 0.3 %, is in the tolerance)."""
    res = run("preselect_34_force")
    ev = s15.sync_events(res, 2)
    t_s = ev["synchronising"]
    dw = float(np.interp(t_s + 1e-9, res.t, res["sync2.w_rel"]))
    g = GEOMETRY
    x = g.s_ring / g.s_detent
    F = ENGAGEMENT.F_max - g.F_detent * x * math.exp((1 - x * x) / 2)
    T_C = g.mu_cone * F * g.r_cone / math.sin(g.alpha_cone)
    r = GB.ratio(4)
    J_free = free_side_inertia(4)
    J_hub = TR.clutches.J_hub * r ** 2                      # the clutch hub, reflected to the gear
    J_gear_side = J_free - J_hub
    decel = (T_C + SHIFT15.idle_drag * r) / J_free
    t_closed = dw / decel
    k = GB.c_input_shaft / r ** 2
    omega = math.sqrt(k * J_free / (J_gear_side * J_hub))
    swing = (T_C / J_gear_side - T_C / J_free) / omega
    # the synchroniser hub, dragged forward by the cone, swings on its output shaft (pinion side held by the
    # vehicle): T_C / (J_sync_hub omega_hub)
    J_sh = TR.synchronisers.J_hub
    swing += T_C / (J_sh * math.sqrt(GB.c_output_shaft / J_sh))
    t_sim = ev["unblocking"] - t_s
    assert dw > 50.0
    assert t_closed - 1.1 * swing / decel - 0.003 * t_closed < t_sim < t_closed + 0.003 * t_closed
    # the cone dissipates T_C times the mean slip over the synchronisation (the swing averages out)
    ps = s15.preselection_summary(res, "3-4")
    assert ps["cone_energy"] == pytest.approx(0.5 * J_free * dw ** 2 * T_C / (T_C + SHIFT15.idle_drag * r),
                                              rel=0.03)
    # the output torque rises while the cone drags the output shaft forward
    assert ps["max_deviation"] > 0.05 * ps["T_before"]


# -- linearisation against the free-vibration model -------------------------------------------------------------
def _natural_frequencies(A):
    ev = np.linalg.eigvals(A)
    return ev[ev.imag > 1e-6]


@pytest.mark.parametrize("t_point, state", [(0.27, "3rd_c1_sync2_4th"), (1.45, "4th_c2_sync1_3rd")])
def test_linearisation_matches_the_free_vibration_model(t_point, state):
    """At a steady point of each clutch state (clutch 1 stuck before the hand-over, clutch 2 after lock-up) the
    transient model's oscillatory eigenvalues contain the free-vibration model's, both with the same drag
    linearised at the same point: the free-vibration model with its default (tangent) drag at the run's engine
    speed (oil at the record's 80 degC, as the run), the transient model's nonlinear drag elements linearised
    there, with the mesh loads of the state (the transient's transmitted-load meshes set to the state's
    constant loads by k_in = 0, T_idle = load) and the needle bearings the state locks switched off (the free-vibration model leaves them out). With the blocker
    ring's relative inertia switched off (J_ring -> 1e-8) the natural frequencies agree to 1e-4; the remaining
    differences are damping: the engine map's slope and the road load, absent from the free-vibration model.
    With the ring's inertia (the Synchroniser takes it relative to the hub: J_ring (a_gear - a_hub)) the
    frequencies below 1 kHz move by < 0.3 % and the two gear-on-synchroniser modes near 2 kHz drop by < 7 %.
    """
    res = run("combined_34")
    op = res.at(t_point)
    k_stuck = int(d15.parse_state(state).clutch)
    assert op.modes[f"clutch{k_stuck}"] == "stuck" and op.modes["sync1"] == op.modes["sync2"] == "engaged"
    cm = ac.compile_model(res.model)
    w_e = float(np.interp(t_point, res.t, res["engine.w"]))
    ref_lin = ac.linearize(ac.compile_model(d15.model(state=state, engine_speed=w_e)), modes=d15.modes_of(state))
    ref = _natural_frequencies(ref_lin.A)
    assert len(ref) == 14
    _, loads = state_operating_point(state)
    # the held gears' meshes and the final drives follow the teeth torque (mesh_loads='transmitted', the
    # default): k_in = 0 and T_idle = the state's load make them the constant-load element; the others: T_load
    st = d15.parse_state(state)
    followed = {f"mesh{st.sync1}", f"mesh{st.sync2}", "final_drive1", "final_drive2"}
    same = {}
    for m in PLACEHOLDER_DRAG.meshes:
        load = loads.get(m.name, {}).get("T_load", m.T_idle)
        same.update({f"drag_{m.name}.k_in": 0.0, f"drag_{m.name}.T_idle": load} if m.name in followed
                    else {f"drag_{m.name}.T_load": load})
    for name in locked_elements(state):
        if name.startswith("needle_"):
            same.update({f"drag_{name}.f0": 0.0, f"drag_{name}.f1": 0.0})
    assert same == s15.linearisation_params(state)
    no_ring = _natural_frequencies(ac.linearize(cm, op, params={**same, "sync1.J_ring": 1e-8,
                                                                "sync2.J_ring": 1e-8}).A)
    ring = _natural_frequencies(ac.linearize(cm, op, params=same).A)
    for e in ref:
        match = no_ring[np.argmin(np.abs(no_ring - e))]
        assert abs(match) == pytest.approx(abs(e), rel=1e-4)
        assert abs(match.real - e.real) < 0.02 * abs(e)           # damping: map slope and road load only
        near = ring[np.argmin(np.abs(np.abs(ring) - abs(e)))]
        if abs(e) / (2 * math.pi) < 1e3:
            assert abs(near) == pytest.approx(abs(e), rel=3e-3)
        else:
            assert 0.93 * abs(e) < abs(near) < abs(e)
    rows = s15.frequency_comparison(res, t_point, state)
    assert [f0 for f0, _, _ in rows] == pytest.approx(sorted(abs(ref) / (2 * math.pi)), rel=1e-12)


def test_engaged_synchroniser_is_the_record_spring():
    geo = s15.sync_geometry(TR)
    assert (geo.c_teeth, geo.d_teeth) == (TR.synchronisers.c, TR.synchronisers.d)
    m = s15.model(scenario="shift", sync_actuation="force")
    for k in (1, 2):
        sync = m.components[f"sync{k}"]
        assert isinstance(sync, s15.EngagedSynchroniser)
        assert sync.value("c_teeth") == TR.synchronisers.c
    # the drag helper's component names are kept
    for name in ("clutch_drum", "hub1", "hub2", "pinions1", "pinions2", "sync_hub1", "sync_hub2", "pinion1",
                 "pinion2", "carrier", *(f"gear{g}" for g in range(1, 7))):
        assert name in m.components


# -- typed errors ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, exc, words", [
    (dict(scenario="kickdown"), ModelError, ["scenario", "kickdown", "preselect"]),
    (dict(sync_actuation="magnet"), ModelError, ["sync_actuation", "magnet", "hydraulic"]),
    (dict(shift="3-5"), ModelError, ["shift", "3-5"]),
    (dict(shift="third"), ModelError, ["shift", "third"]),
    (dict(throttle=1.5), ParameterError, ["throttle", "1.5"]),
    (dict(controller="pid"), ModelError, ["controller", "pid"]),
    (dict(drag="viscous"), ModelError, ["drag", "viscous", "constant"]),
    (dict(T_oil=20.0), ParameterError, ["T_oil", "20.0", "kelvin"]),
    (dict(drag=False, T_oil=330.0), ModelError, ["T_oil", "drag=True"]),
])
def test_bad_options(kw, exc, words):
    with pytest.raises(exc) as info:
        s15.model(**kw)
    text = str(info.value) + str(getattr(info.value, "hint", ""))
    for w in words:
        assert w in text


def test_cli_rejects_a_bad_scenario(capsys):
    with pytest.raises(SystemExit):
        s15.main(["--scenario", "nope"])
    assert "scenario" in capsys.readouterr().err


# -- the full downshift, the other actuation, the report --------------------------------------------------------
@pytest.mark.parametrize("scenario, shift, actuation", [("combined", "4-3", "hydraulic"), ("shift", "3-4", "force"),
                                                        ("preselect", "4-3", "pressure")])
def test_full_runs_energy_and_lockup(scenario, shift, actuation):
    res = s15.simulate(scenario, shift, sync_actuation=actuation)
    eb = s15.energy_balance(res)
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb
    if scenario != "preselect":
        q = s15.metrics(res, shift)
        assert np.isfinite(q.t_lockup) and 0.3 < q.shift_time < 0.6
    else:
        assert s15.sync_events(res, 1)["engaged"] < res.t[-1]


def test_report_writes_the_comparison(tmp_path):
    path = s15.report("shift", "3-4", tmp_path, sync_actuation="force")
    text = path.read_text()
    for w in ("4-DOF vs 15-DOF", "shift time", "oscillation frequency after lock-up", "good enough",
              "Real-time factor", "residual"):
        assert w in text
    assert (tmp_path / "dct_shift_15dof_shift_34.png").exists()
