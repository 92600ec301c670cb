"""Mesh-friction loads that follow the clutch hand-over in the 15-DOF shift (acausal.models.dct_shift_15dof,
mesh_loads='transmitted'; acausal.library.drag.GearMeshFrictionTransmitted).

Checked against:
* the mesh-friction law written out again here in numpy (ISO/TR 14179-2 form of the GearMeshFriction docstring,
  the oil viscosity from the Oil record), evaluated at the logged transmitted torque, for every loaded mesh and
  every sample of the run; the idler meshes at their constant idle load;
* the torque balance of each path, written here from the logged torques of the components (engine source,
  clutches, every drag element on the path's bodies, the synchroniser ring) and the logged accelerations of the
  path's inertias (massless springs pass their torque unchanged, ideal gears reflect it by the ratio): the
  synchroniser teeth torque that loads the meshes is the torque the path passes through its gear;
* the closed form of `state_operating_point` (the engaged gear's mesh at the engine torque, its final drive at
  the engine torque times the ratio, every other mesh at its idle torque) before the shift and after lock-up,
  with the engine torque less the upstream inertia and drag torques; the off-going path after the hand-over
  carries only the torque of its own drag (an idle-level load);
* the energy balance of every run (engine + actuator work = stored-energy change + dissipation, the drag's loss
  power included);
* the linearisation: with `linearisation_params` the transmitted-load model linearises to exactly the
  static-load model's A matrix (one model, two analyses).

Runs (the default transmitted loads): the combined pre-selection and 3-4 power-on upshift with hydraulic
synchroniser actuation (1.5 s) and the combined 4-3 downshift with a prescribed fork force up to 0.1 s after its
phases (lock-up is before), the models of test_dct_shift_15dof. The linearisation comparison compiles the
static-load model of the combined 3-4 as well, and is also made on a small two-inertia model.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.errors import ModelError, ParameterError
from acausal.library.drag import GearMeshFriction, GearMeshFrictionTransmitted
from acausal.library.blocks import Constant
from acausal.library.rotational import Inertia
from acausal.library.synchroniser import cone_torque, index_torque
from acausal.models import dct_shift_15dof as s15
from acausal.models import powertrain_drag as pdg
from acausal.models.dct_shift_control import ShiftSettings
from acausal.models.params.drag import PLACEHOLDER_DRAG as REC
from acausal.models.params.drag import state_operating_point
from acausal.models.params.transmission import TRANSMISSION as TR
from path_balance import ENGINE_SIDE, PATH_GEARS, external_less_inertia
from test_dct_shift_15dof import run as _shift_run

GB = TR.gearbox
SETTINGS = ShiftSettings()


def run(key):
    """The runs of this module: test_dct_shift_15dof's (`combined_43` is its reduced combined 4-3), simulated
    once per session."""
    return _shift_run({"combined_43": "combined_43_reduced"}.get(key, key))


def shift_of(key):
    return {"combined_34": "3-4", "combined_43": "4-3"}[key]


def law_numpy(w, T_load, e, T_oil):
    """GearMeshFriction's law by hand (its docstring): tau = mu_m H_V T_load w / w_s with
    mu_m = 0.048 (F_bt/b / (v_sum rho_red))**0.2 eta**-0.05 Ra**0.25 X_L in N, mm, m/s, mPa s, um."""
    v = e.value
    ws = np.sqrt(w ** 2 + v("w_small") ** 2)
    F_bt = T_load / (v("r_w") * np.cos(v("alpha_wt")))
    v_sum = 2 * ws * v("r_w") * np.sin(v("alpha_wt"))
    eta = REC.oil.mu(T_oil) * 1e3
    mu_m = 0.048 * ((F_bt / (v("b") * 1e3)) / (v_sum * v("rho_red") * 1e3)) ** 0.2 * eta ** -0.05 \
        * (v("Ra") * 1e6) ** 0.25 * v("X_L")
    return mu_m * v("H_V") * T_load * w / ws


# -- the loss law at the transmitted torque ----------------------------------------------------------------------
@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_mesh_loss_is_the_law_at_the_transmitted_torque(key):
    """Every loaded mesh (the two gears' meshes and both final drives): T_load = sqrt((k T_teeth)**2 + T_idle**2)
    from the logged synchroniser teeth torque (k = 1/ratio for a gear mesh, 1 for a final drive), and the
    logged friction torque is the law at that load, sample by sample; the idler meshes at their idle load.
    The loads sweep from idle to full load through the hand-over."""
    res = run(key)
    a, b = (int(x) for x in shift_of(key).split("-"))
    m = res.model
    T_oil = REC.T_oil
    loaded = {f"mesh{a}": (1 if a % 2 else 2, 1 / GB.ratio(a)), f"mesh{b}": (1 if b % 2 else 2, 1 / GB.ratio(b)),
              "final_drive1": (1, 1.0), "final_drive2": (2, 1.0)}
    got = s15.transmitted_meshes(shift_of(key))
    assert set(got) == set(loaded)
    for name, (path, k_in) in loaded.items():                # (path, 1 / ratio): approx() takes no nesting
        assert got[name][0] == path and got[name][1] == pytest.approx(k_in, rel=1e-12), name
    for spec in REC.meshes:
        e = m.components[f"drag_{spec.name}"]
        w = np.asarray(res[f"drag_{spec.name}.w_rel"])
        if spec.name in loaded:
            assert isinstance(e, GearMeshFrictionTransmitted)
            k, k_in = loaded[spec.name]
            T_load = np.hypot(k_in * np.asarray(res[f"sync{k}.tau_transmitted"]), spec.T_idle)
            assert np.allclose(res[f"drag_{spec.name}.T_load"], T_load, rtol=1e-9, atol=0)
        else:
            assert type(e) is GearMeshFriction and e.value("T_load") == spec.T_idle
            T_load = spec.T_idle
        tau = law_numpy(w, T_load, e, T_oil)
        assert np.allclose(res[f"drag_{spec.name}.tau"], tau, rtol=1e-8, atol=1e-12), spec.name
    # the transmitted torque is the teeth torque wherever no cone or chamfer torque acts (or has decayed
    # from the lag): the engaged synchroniser throughout, the pre-selecting one 20 lag times after it meshed
    for k in (1, 2):
        sync = m.components[f"sync{k}"]
        teeth, tt = np.asarray(res[f"sync{k}.tau_teeth"]), np.asarray(res[f"sync{k}.tau_transmitted"])
        meshed = np.isin(res.modes[f"sync{k}"], ("meshing", "engaged", "disengaging"))
        first = np.flatnonzero(meshed)[0]
        after = meshed & (res.t > res.t[first] + 20 * sync.value("t_load"))
        assert after.sum() > 100 and np.allclose(tt[after], teeth[after], rtol=0, atol=1e-6), k
    # through the hand-over the off-going gear's mesh unloads and the on-coming one takes the load
    T_a, T_b = res[f"drag_mesh{a}.T_load"], res[f"drag_mesh{b}.T_load"]
    assert T_a[0] > 60 and T_a[-1] < 3 and T_b[0] < 3 and T_b[-1] > 60


# -- the cone and chamfer torques of the pre-selection ---------------------------------------------------------
def lag(t, u, T):
    """The first-order lag T y' = u - y, y(t0) = 0, of samples u(t), exact for u linear between samples (the
    result holds an event instant twice: a zero-length step keeps y)."""
    y = np.zeros_like(u)
    for n in range(len(t) - 1):
        h = t[n + 1] - t[n]
        if h <= 0:
            y[n + 1] = y[n]
            continue
        s = (u[n + 1] - u[n]) / h
        y[n + 1] = u[n + 1] - s * T + (y[n] - u[n] + s * T) * math.exp(-h / T)
    return y


def slip_torque(res, k):
    """The torque synchroniser k passes to its hub outside the meshed phases, from its logged axial loads and
    the library's closed forms (dct_physics.md 4.2): sign(w_rel) cone_torque(F_cone) while synchronising,
    sign(w_rel) index_torque(F_ax) on the ring chamfer while unblocking, dog_side index_torque(F_ax) on the dog
    chamfer while indexing; 0 in the other phases."""
    P = res.params
    pre = f"sync{k}."
    phase = res.modes[f"sync{k}"]
    F_cone, F_ax = np.asarray(res[pre + "F_cone"]), np.asarray(res[pre + "F_ax"])
    cone = cone_torque(F_cone, mu_cone=P[pre + "mu_cone"], r_cone=P[pre + "r_cone"],
                       alpha_cone=P[pre + "alpha_cone"], n_cones=P[pre + "n_cones"])
    ring = index_torque(F_ax, mu_chamfer=P[pre + "mu_chamfer"], r_chamfer=P[pre + "r_chamfer"],
                        beta_chamfer=P[pre + "beta_chamfer"])
    dog = index_torque(F_ax, mu_chamfer=P[pre + "mu_dog"], r_chamfer=P[pre + "r_dog"], beta_chamfer=P[pre + "beta_dog"])
    # the slip direction when the sleeve met the ring: the sign of w_rel at the start of synchronising
    sync = np.flatnonzero(phase == "synchronising")
    sigma = np.sign(res[pre + "w_rel"][sync[0]])
    out = np.zeros_like(F_cone)
    out[phase == "synchronising"] = sigma * cone[phase == "synchronising"]
    out[phase == "unblocking"] = sigma * ring[phase == "unblocking"]
    out[phase == "indexing"] = P[pre + "dog_side"] * dog[phase == "indexing"]
    assert not np.isin(phase, ("clash", "tooth_clash")).any()          # the record's design blocks
    return out, sigma


@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_cone_torque_loads_the_oncoming_mesh_while_synchronising(key):
    """Pre-selection: the on-coming synchroniser passes its cone torque (then the ring and dog chamfer torques) to
    its hub, and the on-coming gear's mesh and its final drive carry it. The expected load is computed here from
    the logged F_cone, F_ax and the library's closed forms `cone_torque`, `index_torque` (independent of the
    model's equations), delayed by the documented lag t_load (integrated here in closed form over the samples):
    T_load = sqrt((k T)**2 + T_idle**2) sample by sample, and the mesh loss is the loss law (numpy, here) at it.
    20 lag times into the synchronising phase the load is the cone torque itself within the lag's offset
    t_load |dT/dt|. The slip direction: a 3-4 upshift brakes the faster gear 4 (w_rel > 0, the cone drives the
    output forward), a 4-3 downshift speeds gear 3 up (w_rel < 0)."""
    res = run(key)
    a, b = (int(x) for x in shift_of(key).split("-"))
    k_on = 1 if b % 2 else 2
    sync = res.model.components[f"sync{k_on}"]
    T_f = sync.value("t_load")
    t = np.asarray(res.t)
    phase = res.modes[f"sync{k_on}"]
    slip, sigma = slip_torque(res, k_on)
    assert sigma == (1 if b > a else -1)
    # the mu table factors are 1 (default tables): the cone law's mu is the parameter
    win = phase == "synchronising"
    assert np.allclose(res[f"sync{k_on}.mu_eff"][win], res.params[f"sync{k_on}.mu_cone"], rtol=1e-12)
    want = np.asarray(res[f"sync{k_on}.tau_teeth"]) + lag(t, slip, T_f)
    got = np.asarray(res[f"sync{k_on}.tau_transmitted"])
    scale = np.max(np.abs(slip))
    assert scale > 30                                   # tens of N m of cone torque
    pre = t < t[np.flatnonzero(phase == "meshing")[0]] + 0.02
    assert np.max(np.abs(got[pre] - want[pre])) < 2e-3 * scale
    # within the synchronising phase, after 20 lag times: the cone torque up to the lag's offset
    t0, t1 = t[win][0], t[win][-1]
    assert 0.005 < t1 - t0 < 0.04          # the cone phase: 11 ms hydraulic 3-4, 26 ms with the 4-3 force ramp
    inner = win & (t > t0 + 20 * T_f)
    rate = np.max(np.abs(np.diff(slip[inner]) / np.diff(t[inner])))
    assert np.max(np.abs(got[inner] - slip[inner])) <= 1.05 * T_f * rate + 1e-3 * scale
    # the on-coming gear's mesh (k = 1/ratio, at its pinion) and its final drive carry it; the loss law at it
    T_oil = REC.T_oil
    for mesh, k_in in ((f"mesh{b}", 1 / GB.ratio(b)), (f"final_drive{k_on}", 1.0)):
        spec = REC.specs()[mesh]
        e = res.model.components[f"drag_{mesh}"]
        T_load = np.hypot(k_in * want, spec.T_idle)
        assert np.max(np.abs(res[f"drag_{mesh}.T_load"][pre] - T_load[pre])) < 2e-3 * k_in * scale, mesh
        w = np.asarray(res[f"drag_{mesh}.w_rel"])
        tau = law_numpy(w, T_load, e, T_oil)
        assert np.allclose(res[f"drag_{mesh}.tau"][inner], tau[inner], rtol=2e-3, atol=0), mesh
        # the cone torque is the load: far above the mesh's idle torque
        assert np.min(res[f"drag_{mesh}.T_load"][inner]) > 10 * spec.T_idle, mesh


@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_preselection_mesh_friction_grows_by_the_cone_share(key):
    """The mesh-friction energy of the run against the former definition (loads from the teeth torque only),
    computed here from the logged speeds and torques with the loss law in numpy: the difference is the loss of
    the on-coming gear's mesh and final drive at the cone and chamfer torques over the pre-selection, and it
    is what the logged energies differ by."""
    res = run(key)
    a, b = (int(x) for x in shift_of(key).split("-"))
    k_on = 1 if b % 2 else 2
    t = np.asarray(res.t)
    loaded = s15.transmitted_meshes(shift_of(key))
    T_oil = REC.T_oil
    E_new, E_old = 0.0, 0.0
    for spec in REC.meshes:
        name = spec.name
        e = res.model.components[f"drag_{name}"]
        w = np.asarray(res[f"drag_{name}.w_rel"])
        if name in loaded:
            k, k_in = loaded[name]
            teeth = np.asarray(res[f"sync{k}.tau_teeth"])
            old = law_numpy(w, np.hypot(k_in * teeth, spec.T_idle), e, T_oil) * w
        else:
            old = law_numpy(w, spec.T_idle, e, T_oil) * w
        E_old += float(np.sum(np.diff(t) * 0.5 * (old[1:] + old[:-1])))
        E_new += float(np.sum(np.diff(t) * 0.5 * (np.asarray(res[f"drag_{name}.loss_power"])[1:]
                                                   + np.asarray(res[f"drag_{name}.loss_power"])[:-1])))
    assert E_new == pytest.approx(s15.mesh_friction_energy(res), rel=1e-12)
    # the cone's share: the on-coming mesh and final drive at the lagged cone/chamfer torque of `slip_torque`
    slip, _ = slip_torque(res, k_on)
    teeth = np.asarray(res[f"sync{k_on}.tau_teeth"])
    T_in = teeth + lag(t, slip, res.model.components[f"sync{k_on}"].value("t_load"))
    share = 0.0
    for mesh, k_in in ((f"mesh{b}", 1 / GB.ratio(b)), (f"final_drive{k_on}", 1.0)):
        spec = REC.specs()[mesh]
        e = res.model.components[f"drag_{mesh}"]
        w = np.asarray(res[f"drag_{mesh}.w_rel"])
        dp = (law_numpy(w, np.hypot(k_in * T_in, spec.T_idle), e, T_oil)
              - law_numpy(w, np.hypot(k_in * teeth, spec.T_idle), e, T_oil)) * w
        share += float(np.sum(np.diff(t) * 0.5 * (dp[1:] + dp[:-1])))
    assert share > 0.05                                  # J: tenths of a joule over the cone phase
    assert E_new - E_old == pytest.approx(share, rel=2e-3)
    assert 1e-4 < share / E_new < 0.05                   # a small part of the run's mesh friction


# -- the torque balance of a path -------------------------------------------------------------------------------
def check_loads(res, win, T_net, state, loaded, idle, bal_idle, below=None, share=0.1):
    """At 20 points of `win`: the meshes `loaded` carry the load of `state_operating_point(state)` at the engine
    torque T_net (to 1e-3); each mesh of `idle` ((name, reflection factor)), not loaded in that state, carries
    the idle path's own torque balance `bal_idle` (within 0.02 N m), both floored at the mesh's idle torque;
    `below` (mesh -> driving mesh): each such load under `share` of the driving mesh's."""
    idx = np.flatnonzero(win)
    for j in range(0, len(idx), max(1, len(idx) // 20)):
        i = idx[j]
        _, loads = state_operating_point(state, engine_torque=float(T_net[j]))
        for mesh in loaded:
            want = math.hypot(loads[mesh]["T_load"], REC.specs()[mesh].T_idle)
            assert res[f"drag_{mesh}.T_load"][i] == pytest.approx(want, rel=1e-3), mesh
        for mesh, kin in idle:
            assert mesh not in loads                              # static: its idle torque
            want = math.hypot(kin * bal_idle[i], REC.specs()[mesh].T_idle)
            assert res[f"drag_{mesh}.T_load"][i] == pytest.approx(want, abs=0.02), mesh
            if below:
                assert res[f"drag_{mesh}.T_load"][i] < share * res[f"drag_{below[mesh]}.T_load"][i]


def path_bodies(k, with_engine):
    """Inertias of path k (hub, input-shaft pinions, the idler gears) with their reflection factor to the
    input shaft (1, or 1/ratio for a gear), and the engine side (factor 1) if `with_engine`."""
    f = {f"hub{k}": 1.0, f"pinions{k}": 1.0, **{f"gear{g}": 1 / GB.ratio(g) for g in PATH_GEARS[k]}}
    if with_engine:
        f.update({n: 1.0 for n in ENGINE_SIDE})
    return f


def teeth_torque_balance(res, k, gear, with_engine):
    """The torque [N m] the synchroniser teeth of path k carry (gear to hub), from the path's torque balance:
    sum over its bodies of (external torque - J a) times the reflection factor = (tau_teeth + J_ring a_ring)/r,
    r the ratio of the engaged gear. External torques: the engine source, the clutches whose one side only is
    in the set, every drag element acting on a body of the set (-tau on its body, +tau on its reference)."""
    f = path_bodies(k, with_engine)
    m = res.model
    total = external_less_inertia(res, f, REC, lambda name: m.components[name].value("J"))
    J_ring = m.components[f"sync{k}"].value("J_ring")
    return GB.ratio(gear) * total - J_ring * np.asarray(res[f"sync{k}.a_ring"])


@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_loads_before_the_shift_are_the_operating_point(key):
    """Before the hand-over (clutch a stuck, both gears engaged): the teeth torque of the driving path is its
    torque balance; the loads are those of `state_operating_point` for the pre-shift state at the engine torque
    less the upstream inertia and drag torques; the
    final drive's load is the output shaft's torque within the synchroniser hub's and pinion's share (< 1 N m);
    the on-coming gear's mesh and final drive carry only the idle path's drag and inertia torque (torque
    balance of its hub, pinions and idler gears without the engine: a few N m at the gear while the shuffle
    the pre-selection excited rings), floored at their idle torque: under a tenth of the driving path's."""
    res = run(key)
    shift = shift_of(key)
    a, b = (int(x) for x in shift.split("-"))
    k_off, k_on = (1 if a % 2 else 2), (1 if b % 2 else 2)
    t = res.t
    win = (t > SETTINGS.t_shift - 0.1) & (t < SETTINGS.t_shift - 0.005)
    assert res.modes[f"clutch{k_off}"][np.argmax(win)] == "stuck"
    teeth = np.asarray(res[f"sync{k_off}.tau_teeth"])
    balance = teeth_torque_balance(res, k_off, a, with_engine=True)
    assert np.max(np.abs(teeth[win] - balance[win])) < 1e-3 * np.max(teeth[win])
    bal_idle = teeth_torque_balance(res, k_on, b, with_engine=False)    # the idle path: its drag only
    idle = np.asarray(res[f"sync{k_on}.tau_teeth"])
    assert np.max(np.abs(idle[win] - bal_idle[win])) < 0.02
    # the engine torque less the upstream inertia and drag torques (the inertia torques of the shuffle the
    # pre-selection excited move it by up to 28 % of the engine torque here)
    T_net = balance[win] / GB.ratio(a)
    check_loads(res, win, T_net, s15.pre_shift_state(shift), (f"mesh{a}", f"final_drive{k_off}"),
                ((f"mesh{b}", 1 / GB.ratio(b)), (f"final_drive{k_on}", 1.0)), bal_idle,
                below={f"mesh{b}": f"mesh{a}", f"final_drive{k_on}": f"final_drive{k_off}"})
    shaft = -np.asarray(res[f"output_shaft{k_off}.tau"])[win]
    assert np.max(np.abs(np.asarray(res[f"drag_final_drive{k_off}.T_load"])[win] - shaft)) < 1.0
    # the static option's load of the old gear's mesh is the record's 50 N m, well below what it transmits on
    # average before the shift (the shuffle moves it by +-15 N m)
    assert np.mean(res[f"drag_mesh{a}.T_load"][win]) > 1.4 * TR.engine_torque


@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_after_the_handover_the_oncoming_path_carries_the_load(key):
    """After lock-up (clutch b stuck, clutch a open): the on-coming path's teeth torque is its torque balance
    with the engine, its mesh and final drive at `state_operating_point` of the post-shift state at the engine
    torque less the upstream inertia and drag; the off-going path's teeth carry only the torque of its own drag
    and inertia (torque balance of hub, pinions and idler gears without the engine: a few tenths of a N m to
    2 N m), so its loads are its idle torque within that."""
    res = run(key)
    shift = shift_of(key)
    a, b = (int(x) for x in shift.split("-"))
    k_off, k_on = (1 if a % 2 else 2), (1 if b % 2 else 2)
    q = s15.metrics(res, shift)
    t = res.t
    win = t > q.t_lockup + 0.05
    assert win.sum() > 20 and res.modes[f"clutch{k_on}"][-1] == "stuck" and res.modes[f"clutch{k_off}"][-1] == "free"
    on = np.asarray(res[f"sync{k_on}.tau_teeth"])
    bal_on = teeth_torque_balance(res, k_on, b, with_engine=True)
    assert np.max(np.abs(on[win] - bal_on[win])) < 1e-3 * np.max(on[win])
    off = np.asarray(res[f"sync{k_off}.tau_teeth"])
    bal_off = teeth_torque_balance(res, k_off, a, with_engine=False)
    assert np.max(np.abs(off[win] - bal_off[win])) < 0.02
    assert 0.1 < np.max(np.abs(off[win])) < 2.5
    T_net = bal_on[win] / GB.ratio(b)            # the engine torque less the inertia torques of the shuffle
    post = {4: "4th_c2_sync1_3rd", 3: "3rd_c1_sync2_4th"}[b]           # gear b on clutch b, gear a held
    check_loads(res, win, T_net, post, (f"mesh{b}", f"final_drive{k_on}"),
                ((f"mesh{a}", 1 / GB.ratio(a)), (f"final_drive{k_off}", 1.0)), bal_off,
                below={f"mesh{a}": f"mesh{b}", f"final_drive{k_off}": f"mesh{b}"}, share=0.05)


# -- energy balance ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["combined_34", "combined_43"])
def test_energy_balance(key):
    """engine work + actuator work = stored-energy change + dissipation; the drag term is the loss integral of
    every drag element (the transmitted-load meshes included), each dissipating (loss_power >= 0)."""
    res = run(key)
    eb = s15.energy_balance(res)
    names = [f"drag_{n}" for n in REC.specs()]
    for n in names:
        assert np.min(res[f"{n}.loss_power"]) >= -1e-9, n
    assert eb["drag"] == pytest.approx(sum(eb["parts"][n] for n in names), rel=1e-12)
    mesh = s15.mesh_friction_energy(res)
    assert mesh == pytest.approx(sum(eb["parts"][f"drag_{s.name}"] for s in REC.meshes), rel=1e-12)
    assert mesh > 100 * 2e-5 * eb["engine_work"]
    assert eb["engine_work"] > 1e3
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb


# -- one model, two analyses --------------------------------------------------------------------------------------
def test_constant_load_parameters_linearise_to_the_static_element():
    """The next test on a small model: a transmitted-load mesh with k_in = 0, T_idle = L on an inertia that a
    spring ties to a second inertia whose torque feeds T_in linearises to the GearMeshFriction at T_load = L
    (the same A matrix); with k_in != 0 the spring deflection enters the friction (A differs)."""
    from acausal.library.rotational import SpringDamper
    from acausal.library.rotational.sensors import RelAngleSensor
    from acausal.library.blocks import Gain

    def build(transmitted):
        m = ac.Model("lin_mesh_" + ("t" if transmitted else "s"))
        j1, j2 = m.add(Inertia("j1", J=0.01)), m.add(Inertia("j2", J=0.02))
        sp = m.add(SpringDamper("sp", c=1e3, d=0.5))
        m.connect(j1.flange_b, sp.flange_a)
        m.connect(sp.flange_b, j2.flange_a)
        if transmitted:
            e = m.add(GearMeshFrictionTransmitted("e", r_w=0.03, k_in=0.5, T_idle=1.0))
            sens = m.add(RelAngleSensor("sens"))
            gain = m.add(Gain("gain", k=1e3))
            m.connect(j1.flange_b, sens.flange_a)
            m.connect(j2.flange_a, sens.flange_b)
            m.connect(sens.phi_rel, gain.u)
            m.connect(gain.y, e.T_in)
        else:
            e = m.add(GearMeshFriction("e", r_w=0.03, T_load=40.0))
        m.connect(j1.flange_a, e.flange)
        return ac.compile_model(m)
    cm_t, cm_s = build(True), build(False)
    op = {"j1.w": 150.0, "j2.w": 150.0, "sp.phi_rel": 0.03, "sp.w_rel": 0.0, "j1.phi": 0.0, "j2.phi": 0.03}
    x_t = {k: v for k, v in op.items() if k in cm_t.state_names}
    x_s = {k: v for k, v in op.items() if k in cm_s.state_names}
    assert sorted(x_t) == sorted(cm_t.state_names) and sorted(x_s) == sorted(cm_s.state_names)
    A_s = ac.linearize(cm_s, x_s).A
    A_t = ac.linearize(cm_t, x_t, params={"e.k_in": 0.0, "e.T_idle": 40.0}).A
    order_t = [cm_t.state_names.index(n) for n in cm_s.state_names]
    A_t = A_t[np.ix_(order_t, order_t)]
    assert np.max(np.abs(A_t - A_s)) < 1e-12 * np.max(np.abs(A_s))
    A_c = ac.linearize(cm_t, x_t).A[np.ix_(order_t, order_t)]
    assert np.max(np.abs(A_c - A_s)) > 1e-6 * np.max(np.abs(A_s))


def test_linearisation_equals_the_static_load_model():
    """`linearisation_params` turns each transmitted-load mesh into the constant-load element of the state
    (k_in = 0, T_idle = the state's load): the transmitted model's A matrix at a steady point before the shift
    is the static-load model's with its own linearisation parameters."""
    res = run("combined_34")
    state = "3rd_c1_sync2_4th"
    t_p = SETTINGS.t_shift - 0.03
    op = res.at(t_p)
    cm_t = ac.compile_model(res.model)
    cm_s = ac.compile_model(s15.model(scenario="combined", shift="3-4", sync_actuation="hydraulic",
                                      mesh_loads="static"))
    assert cm_t.state_names == cm_s.state_names
    pl_t = s15.linearisation_params(state, mesh_loads="transmitted")
    pl_s = s15.linearisation_params(state, mesh_loads="static")
    assert pl_t["drag_mesh3.k_in"] == 0.0 and pl_t["drag_mesh3.T_idle"] == pl_s["drag_mesh3.T_load"] == 50.0
    A_t = ac.linearize(cm_t, op, params=pl_t).A
    A_s = ac.linearize(cm_s, op, params=pl_s).A
    assert np.max(np.abs(A_t - A_s)) < 1e-9 * np.max(np.abs(A_s))
    # without the parameters the transmitted loads couple the mesh friction to the teeth deflection
    A_free = ac.linearize(cm_t, op).A
    assert np.max(np.abs(A_free - A_s)) > 1e-6 * np.max(np.abs(A_s))


# -- the library element -------------------------------------------------------------------------------------------
def test_element_is_the_mesh_friction_at_the_floored_load():
    """GearMeshFrictionTransmitted on a spinning inertia, fed a constant torque: its torque is GearMeshFriction's
    at sqrt((k_in T_in)**2 + T_idle**2); with k_in = 0 (run-time parameter) GearMeshFriction's at T_idle."""
    m = ac.Model("mesh_load_element")
    j = m.add(Inertia("j", J=0.01))
    e = m.add(GearMeshFrictionTransmitted("e", r_w=0.03, k_in=0.5, T_idle=2.0))
    src = m.add(Constant("src", k=-60.0))
    m.connect(j.flange_b, e.flange)
    m.connect(src.y, e.T_in)
    cm = ac.compile_model(m)
    for k_in, load in ((0.5, math.hypot(30.0, 2.0)), (0.0, 2.0)):
        res = ac.simulate(cm, 0.05, x0={"j.w": 200.0}, params={"e.k_in": k_in})
        ref = GearMeshFriction("ref", r_w=0.03, T_load=load)
        w = np.asarray(res["j.w"])
        assert w[-1] < w[0]
        assert np.allclose(res["e.T_load"], load, rtol=1e-12)
        assert np.allclose(res["e.tau"], [ref.torque(x) for x in w], rtol=1e-9)
        assert e.torque(float(w[0]), T_load=load) == pytest.approx(ref.torque(float(w[0])), rel=1e-12)


# -- typed errors --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, exc, words", [
    (dict(mesh_loads="dynamic"), ModelError, ["mesh_loads", "dynamic", "transmitted"]),
    (dict(mesh_loads="transmitted", drag=False), ModelError, ["mesh_loads", "drag=True"]),
    (dict(mesh_loads="static", drag="constant"), ModelError, ["mesh_loads", "drag=True"]),
])
def test_bad_mesh_load_options(kw, exc, words):
    with pytest.raises(exc) as info:
        s15.model(**kw)
    text = str(info.value) + str(getattr(info.value, "hint", ""))
    for w in words:
        assert w in text


def test_bad_load_signals_and_element_values():
    m = s15.model(scenario="shift", drag=False)
    sig = m.components["sync1"].tau_transmitted
    with pytest.raises(ModelError, match="linearised=False"):
        pdg.add_drag(m, "3rd_c1_sync2_4th", load_signals={"mesh3": (sig, 1.0)})
    with pytest.raises(ModelError) as info:
        pdg.add_drag(m, "3rd_c1_sync2_4th", linearised=False, load_signals={"mesh7": (sig, 1.0),
                                                                            "mesh3": (sig, "x")})
    text = str(info.value) + " ".join(info.value.problems)
    assert "mesh7" in text and "mesh3" in text
    with pytest.raises(ParameterError, match="T_idle"):
        GearMeshFrictionTransmitted("bad", T_idle=0.0)
    with pytest.raises(ModelError, match="T_load"):
        GearMeshFrictionTransmitted("e").torque(10.0)
    # without drag elements the option is irrelevant and the default is accepted
    assert "drag_mesh3" not in s15.model(scenario="shift", drag=False).components
