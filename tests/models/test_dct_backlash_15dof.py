"""Gear-mesh and dog-tooth backlash on the 15-DOF plant (acausal.models.dct_backlash, plant='15dof') against
independent checks.

Checks: the quasi-static start is at rest relative (every contact and shaft keeps its torque until the tip);
with zero backlash and the rigid meshes (dog teeth only) the model is the plain 15-DOF model to the solver
tolerance over the whole run; with zero backlash and the mesh contacts it stays within the phase drift that the
mesh compliance's shift of the shuffle frequency causes (the two models' lowest modes from `ac.linearize`);
with backlash, the engaged path's contacts are lost near the instant the plain model's synchroniser torque
changes sign and regained on the other flank during tip-in and tip-out, at located events; the impact torque
grows with the backlash size (0 and the record's sizes 0.5, 1 and 2 x nominal; one compiled model through
ac.sweep); the energy balance of every run (engine work = kinetic and spring energy change + dissipation, incl.
the contacts' energy beyond the gap), written out here from the model's components; the shuffle frequency
against the lowest mode of the free-vibration model of the state (`dct_powertrain_15dof.model`, linearised);
`add_plant`'s default unchanged; typed errors. Mesh loads (mesh_loads='transmitted', the default): every held
gear's mesh and both final drives are loaded by the torque they transmit, checked against the torque balance of
each path written here from the logged component torques and accelerations, against `state_operating_point` at
the start's net engine torque, and at the idle floor while a contact is in its gap.

The runs with drag are 0.8 s long (the tip at 0.2 s, 1.5 shuffle periods after it); the shuffle fit and the
energy balance without drag run the record's full 1.2 s.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.errors import ModelError
from acausal.library.drag import GearMeshFrictionTransmitted
from acausal.library.rotational import ElastoBacklash, IdealGear, Inertia, SpringDamper
from acausal.library.rotational.gears import BacklashGear
from acausal.models import dct_backlash as bl
from acausal.models import dct_powertrain_15dof as d15
from acausal.models.params.backlash import BACKLASH as REC
from acausal.models.params.drag import PLACEHOLDER_DRAG as DRAG
from acausal.models.params.drag import state_operating_point
from acausal.models.params.transmission import TRANSMISSION as TR
from path_balance import ENGINE_SIDE, PATH_GEARS, external_less_inertia

T_END = 0.8
_RUNS = {}
_MODELS = {}
_COMPILED = {}


def model_of(scenario, backlash, drag=True, meshes=True, mesh_loads=None):
    """The model a run uses (for the energy balance written out from its components)."""
    return bl.model(scenario=scenario, backlash=backlash, drag=drag, plant="15dof", meshes=meshes,
                    mesh_loads=mesh_loads)


def run(scenario, backlash, t_end=T_END, drag=True, meshes=True, mesh_loads=None):
    """The runs of this module, simulated once. Tip-in and tip-out differ only in runtime parameter values (the
    throttle levels, the contacts' b and flank offsets), and the compile cache keys a model by structure and
    name: each structure (plain, contacts, dog teeth only; with or without drag) is compiled once under the
    name of its tip-out model, then run as `bl.simulate` runs it (its own values, its quasi-static x0,
    bl.solver_of('15dof'))."""
    key = (scenario, backlash, t_end, drag, meshes) + (() if mesh_loads is None else (mesh_loads,))
    if key not in _RUNS:
        shared = model_of("tip_out", None if backlash is None else 1.0, drag, meshes, mesh_loads).name
        m = bl.model(scenario=scenario, backlash=backlash, drag=drag, plant="15dof", meshes=meshes,
                     mesh_loads=mesh_loads, name=shared)
        cm = ac.compile_model(m)
        x0 = bl.initial_state(scenario, backlash=backlash, drag=drag, plant="15dof", meshes=meshes,
                              mesh_loads=mesh_loads)
        res = ac.simulate(cm, t_end, x0=x0, **bl.solver_of("15dof"))
        _RUNS[key], _MODELS[key], _COMPILED[key] = res, m, (cm, x0)
    return _RUNS[key]


def on_steps_and_midpoints(res, key):
    """The run of `run(*key)` again, output on its steps and their midpoints (the solver's dense output): the
    trapezoidal rule of the energy integrals on half the spacing, on the same steps (checked)."""
    cm, x0 = _COMPILED[key]
    u = np.unique(res.t)
    fine = ac.simulate(cm, res.t[-1], x0=x0, t_eval=np.union1d(u, 0.5 * (u[1:] + u[:-1])),
                       **bl.solver_of("15dof"))
    assert fine.stats["nsteps"] == res.stats["nsteps"]
    return fine


def on_grid(res, name, grid):
    u, i = np.unique(res.t, return_index=True)
    y = res[name] if isinstance(name, str) else name
    return np.interp(grid, u, y[i])


def integral(t, y):
    return float(np.sum(np.diff(t) * 0.5 * (y[1:] + y[:-1])))


def engaged():
    """(path, gear) of the tips: the record's gear on its clutch's path."""
    return (1 if REC.gear % 2 else 2), REC.gear


def engaged_elements():
    k, g = engaged()
    return (f"mesh{g}.backlash", f"sync{k}")


def energy_terms(res, m):
    """(work, stored change, dissipated) [J] from the components of model m: kinetic energy of every Inertia,
    c/2 phi_rel^2 of every SpringDamper, c/2 (|D| - b/2)^2 of every ElastoBacklash (BacklashGear: its inner
    'backlash') with the run's b, c, phi_rel0, the loss power of every component that has one; the engine's
    work tau w."""
    kin = np.zeros_like(res.t)
    pot = np.zeros_like(res.t)
    loss = np.zeros_like(res.t)
    n_loss = 0
    for name, comp in m.components.items():
        if isinstance(comp, Inertia):
            kin = kin + 0.5 * res.params[f"{name}.J"] * res[f"{name}.w"] ** 2
            continue
        if isinstance(comp, SpringDamper):
            pot = pot + 0.5 * res.params[f"{name}.c"] * res[f"{name}.phi_rel"] ** 2
        elem = f"{name}.backlash" if isinstance(comp, BacklashGear) else name
        if isinstance(comp, (ElastoBacklash, BacklashGear)):
            b, c, off = (res.params[f"{name}.{p}"] for p in ("b", "c", "phi_rel0"))
            D = res[f"{elem}.phi_rel"] - off
            pot = pot + 0.5 * c * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
        try:
            loss = loss + res[f"{elem}.loss_power"]
            n_loss += 1
        except KeyError:
            pass
    # 12 shaft/DMF/tyre springs, 2 synchronisers, 2 clutches and the road load at least (+ meshes, drag)
    assert n_loss >= 17
    work = integral(res.t, res["engine_source.tau"] * res["engine.w"])
    return work, float((kin[-1] + pot[-1]) - (kin[0] + pot[0])), integral(res.t, loss)


def lowest_mode(cm, op=None, params=None, modes=None):
    """Lowest oscillatory eigenfrequency [Hz] of a compiled model linearised at op."""
    ev = np.linalg.eigvals(ac.linearize(cm, op, modes=modes, params=params).A)
    osc = ev[ev.imag > 1e-6]
    return float(np.min(np.abs(osc))) / (2 * math.pi)


# -- the plant option -----------------------------------------------------------------------------------------------
def test_add_plant_default_is_unchanged_and_the_option_replaces_the_contacts():
    plain = d15.model(drag=False)
    for g in range(1, 7):
        assert type(plain.components[f"mesh{g}"]) is IdealGear
    for k in (1, 2):
        assert type(plain.components[f"sync{k}"]) is SpringDamper
    m = model_of("tip_in", 1.0, drag=False)
    k, g = engaged()
    held = {k: g, 3 - k: g + 1}
    for path, gear in held.items():
        assert isinstance(m.components[f"mesh{gear}"], BacklashGear)
        s = m.components[f"sync{path}"]
        assert isinstance(s, ElastoBacklash)
        # the dog teeth are the plant's synchroniser spring
        assert s.value("c") == TR.synchronisers.c and s.value("d") == TR.synchronisers.d
        assert m.components[f"mesh{gear}"].value("c") == pytest.approx(REC.c_mesh(gear, TR))
    for free in set(range(1, 7)) - set(held.values()):
        assert type(m.components[f"mesh{free}"]) is IdealGear
    dog = model_of("tip_in", 1.0, drag=False, meshes=False)
    assert all(type(dog.components[f"mesh{x}"]) is IdealGear for x in range(1, 7))
    assert isinstance(dog.components["sync1"], ElastoBacklash)
    # "dog": None: mesh backlash only, the synchroniser from couple (here the free-vibration model's spring)
    mm = ac.Model("mesh_only")
    calls = []

    def couple(m, k, gears, sync_hub):
        calls.append(k)
        s = m.add(SpringDamper(f"sync{k}", c=1.0, d=0.0))
        m.connect(gears[4].flange_b, s.flange_a)
        m.connect(s.flange_b, sync_hub.flange_a)
    src = mm.add(Inertia("src", J=1.0))
    d15.add_plant(mm, TR, src.flange_a, couple=couple, clutch_forces={1: 0.0, 2: 1.0},
                  backlash={1: {"gear": 3, "dog": {"b": 0.01}}, 2: {"gear": 4, "dog": None,
                                                                   "mesh": {"c": 1e6, "d": 1.0, "b": 0.002}}})
    assert calls == [2] and isinstance(mm.components["mesh4"], BacklashGear)
    assert isinstance(mm.components["sync1"], ElastoBacklash) and type(mm.components["mesh3"]) is IdealGear


# -- the quasi-static start --------------------------------------------------------------------------------------------
def test_the_start_is_quasi_static():
    res = run("tip_out", 1.0)
    before, after = res.t < REC.t_tip - 1e-9, res.t > REC.t_tip
    for e in (*bl.contact_names("15dof"), "half_shaft_l", "input_shaft2", "output_shaft1"):
        tau = bl.contact_torque(res, e) if "." in e or e.startswith("sync") else res[f"{e}.tau"]
        # before the tip every torque only drifts with the engine map along the speed; afterwards the shuffle
        assert np.ptp(tau[before]) < 0.02 * np.ptp(tau[after]) + 0.05, e
    for e in bl.contact_names("15dof"):
        assert not [x for x in bl.contact_events(res, e).losses if x < REC.t_tip], e


# -- zero backlash = the model without backlash -------------------------------------------------------------------
NAMES = ("engine.w", "clutch_drum.w", "pinions2.w", "sync_hub2.w", "carrier.w", "vehicle.w", "half_shaft_l.tau",
         "dmf_spring.tau", "sync2.tau", "sync1.tau", "input_shaft1.tau")


def test_zero_backlash_with_rigid_meshes_is_the_plain_model():
    plain, zero = run("tip_out", None), run("tip_out", 0.0, meshes=False)
    assert zero.params["sync1.b"] == 0.0 and zero.params["sync2.b"] == 0.0
    grid = np.linspace(0.0, T_END, 1601)
    for n in NAMES:
        # the same equations (ElastoBacklash with b = 0 is the SpringDamper), the same steps: 1e-14 measured
        a, b = on_grid(plain, n, grid), on_grid(zero, n, grid)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a)), n
    for e in ("sync1", "sync2"):
        assert not bl.contact_events(zero, e).losses


def test_zero_backlash_with_mesh_contacts_follows_the_plain_model():
    plain, zero = run("tip_out", None), run("tip_out", 0.0)
    before = np.linspace(0.0, REC.t_tip, 201)
    for n in NAMES:
        # torques to 1 mN m: the idle path's synchroniser carries only 1.4 N m, and its small transient from the
        # engine map's drift along the speed (about 0.2 mN m) sees the mesh compliance
        a, b = on_grid(plain, n, before), on_grid(zero, n, before)
        assert np.max(np.abs(a - b)) <= 1e-5 * np.max(np.abs(a)) + (1e-3 if n.endswith(".tau") else 0.0), n
    # after the tip the only difference is the meshes' compliance in series: the shuffle runs slower by df
    # (the lowest modes of the two models linearised at their start, contacts closed), a phase drift
    # 2 pi df (t - t_tip) of an oscillation of at most the plain run's peak-to-peak
    k = engaged()[0]
    modes = {f"clutch{k}": "stuck", f"clutch{3 - k}": "free"}
    f_plain = lowest_mode(ac.compile_model(_MODELS["tip_out", None, T_END, True, True]), plain.at(0.0), modes=modes)
    f_zero = lowest_mode(ac.compile_model(_MODELS["tip_out", 0.0, T_END, True, True]), zero.at(0.0),
                         params=bl.backlash_params(0.0, "tip_out", plant="15dof"), modes=modes)
    df = f_plain - f_zero
    assert 0 < df < 0.002 * f_plain
    grid = np.linspace(0.0, T_END, 1601)
    drift = 2 * math.pi * df * (T_END - REC.t_tip)
    for n in NAMES:
        a, b = on_grid(plain, n, grid), on_grid(zero, n, grid)
        bound = 1.5 * drift * np.ptp(a[grid > REC.t_tip]) + 1e-4 * np.max(np.abs(a))
        assert np.max(np.abs(a - b)) <= bound, n


# -- contact loss and regain --------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario, final_flank", [("tip_in", 1), ("tip_out", -1)])
def test_contact_is_lost_and_regained(scenario, final_flank):
    res, plain = run(scenario, 1.0), run(scenario, None)
    k = engaged()[0]
    tau = plain[f"sync{k}.tau"]                      # the plain model's engaged synchroniser, drive negative
    flip = np.flatnonzero((np.sign(tau[1:]) != np.sign(tau[:-1])) & (plain.t[1:] > REC.t_tip))
    t_rev = plain.t[flip[0] + 1]
    events = set(res.t[1:][np.diff(res.t) == 0])     # instants held twice: located events
    for e in engaged_elements():
        ev = bl.contact_events(res, e)
        assert ev.losses and ev.regains, e
        assert min(ev.losses) > REC.t_tip
        assert abs(ev.losses[0] - t_rev) < 0.02, (e, ev.losses[0], t_rev)
        assert set(ev.losses) <= events and set(ev.regains) <= events, e
        state = bl.contact_state(res, e)
        assert state[0] == -final_flank
        t_land = bl.landing(res, e, REC.t_tip)
        assert t_land > ev.losses[0]
        assert state[np.searchsorted(res.t, t_land, side="right") - 1] == final_flank
        assert final_flank in ev.regained_flank
        assert len(ev.regains) in (len(ev.losses), len(ev.losses) - 1)
        # at a located loss the deflection is on the gap's edge
        pre = e.split(".")[0]
        D = res[f"{e}.phi_rel"] - res.params[f"{pre}.phi_rel0"]
        i = np.searchsorted(res.t, ev.losses[0])
        assert abs(abs(D[i]) - res.params[f"{pre}.b"] / 2) <= 1e-9 * res.params[f"{pre}.b"]
    assert bl.clunk(res, REC.t_tip)["peak driveline rate"] > 1.2 * bl.clunk(plain, REC.t_tip)["peak driveline rate"]


# -- impact torque against backlash size ----------------------------------------------------------------------------
def test_impact_torque_grows_with_backlash():
    """The record's three sizes (0.5, 1 and 2 x nominal) through one sweep, with the zero-backlash run as the
    first point of the growth."""
    sizes = (0.5, 1.0, 2.0)
    m = model_of("tip_out", 1.0)

    def residual(res):
        work, stored, lost = energy_terms(res, m)
        return (work - stored - lost) / (abs(work) + abs(stored) + lost)
    sw, df = bl.backlash_study("tip_out", sizes, plant="15dof", t_end=0.45, metrics={"own residual": residual})
    assert not sw.failures
    assert np.all(np.abs(df["own residual"]) <= 1e-7)
    zero = run("tip_out", 0.0)
    for e in engaged_elements():
        impacts = list(df[f"impact {e}"])
        assert all(b > a for a, b in zip(impacts, impacts[1:])), (e, impacts)
        assert impacts[0] > bl.impact_torque(zero, e, REC.t_tip)
    nominal = run("tip_out", 1.0)
    i = sizes.index(1.0)
    for e in engaged_elements():
        assert df[f"impact {e}"][i] == pytest.approx(bl.impact_torque(nominal, e, REC.t_tip), rel=1e-3)


# -- energy balance of every run ----------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario, backlash, drag, meshes",
                         [("tip_in", 1.0, True, True), ("tip_out", 1.0, True, True), ("tip_out", 0.0, True, True),
                          ("tip_out", None, True, True), ("tip_out", 0.0, True, False),
                          ("tip_in", None, True, True), ("tip_in", 1.0, False, True), ("tip_out", 1.0, False, True)])
def test_energy_balance(scenario, backlash, drag, meshes):
    t_end = T_END if drag else REC.t_end
    res = run(scenario, backlash, t_end=t_end, drag=drag, meshes=meshes)
    m = _MODELS[scenario, backlash, t_end, drag, meshes]
    work, stored, lost = energy_terms(res, m)
    scale = abs(work) + abs(stored) + lost
    assert lost > 0 and work != 0
    # The work and the dissipation are trapezoidal integrals over the output grid (the solver's steps), whose
    # error is O(h^2): the same run on its steps and midpoints (dense output) has about a quarter of it
    # (measured ratio 3.9-4.2 without backlash; 2.4-5.7 with it, whose impacts last a few steps), so
    # q = (r_h - r_h/2) 4/3 estimates it and r_h - q is the balance of the trajectory itself, where a missing
    # power term would stay. Measured at rtol 1e-6: r_h up to 8.8e-8 of the turnover (tip-out with backlash),
    # r_h - q from 1e-12 to 4e-9; at rtol 1e-8 r_h - q is below 1e-9 (the solver's error).
    r_h = work - stored - lost
    # The long rattle without drag too: it took other steps on the finer output grid (58 of 19622 at tip-out)
    # while an output point at a segment's end was the dense output's value there, not the step's state, and the
    # next segment started from that round-off. Now the steps are the same; measured r_h - q 7e-10 (tip-in)
    # and 1.7e-9 (tip-out) of the turnover without drag, where the raw residual is 8e-9 and 2.8e-8.
    w2, s2, l2 = energy_terms(on_steps_and_midpoints(res, (scenario, backlash, t_end, drag, meshes)), m)
    assert s2 == pytest.approx(stored, abs=1e-12 * scale)          # the same trajectory
    quadrature = (r_h - (w2 - s2 - l2)) * 4 / 3
    assert abs(r_h - quadrature) <= 1e-8 * scale, (work, stored, lost, quadrature)
    own = bl.energy_balance(res, scenario, backlash=backlash)
    assert own["residual"] == pytest.approx(work - stored - lost, abs=1e-7 * scale)
    if drag:
        assert own["drag"] > 0
    if backlash:
        # the contacts dissipate 0.04-0.08 J: a balance that left them out would fail
        contact_loss = sum(integral(res.t, res[f"{e}.loss_power"]) for e in bl.contact_names("15dof"))
        assert contact_loss > 10 * 1e-7 * scale


# -- mesh loads that follow the transmitted torque -----------------------------------------------------------------
def held():
    """Path -> held gear of the tips (record gear on its path, the next one pre-selected on the other)."""
    k, g = engaged()
    return {k: g, 3 - k: g + 1}


def path_torque(res, k, through):
    """Torque [N m] path k passes on (drive positive) from the torque balance of the bodies before it, written
    here from the logged torques and accelerations: at its held gear g's mesh ('mesh', at the gear's angle: the
    clutch side, the hub, the pinions and the free idler gears, each J a at its own speed, reflected by the ideal
    gears' ratios) or at its dog teeth ('teeth': gear g too). External torques: the engine source (the engaged
    path carries the engine side, the clutch is stuck), the clutches with one side in the set, every drag
    element acting on a body of the set (-tau on its body, +tau on its reference body)."""
    g = held()[k]
    r = TR.gearbox.ratio(g)
    f = {f"hub{k}": 1.0, f"pinions{k}": 1.0, **{f"gear{x}": 1 / TR.gearbox.ratio(x) for x in PATH_GEARS[k]
                                               if x != g or through == "teeth"}}
    if k == engaged()[0]:
        f.update({n: 1.0 for n in ENGINE_SIDE})
    total = external_less_inertia(res, f, DRAG, lambda name: res.params[f"{name}.J"])
    return r * total


@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_mesh_loads_are_the_torque_balance_of_each_path(scenario):
    """With backlash: each held gear's mesh carries its contact torque (k = 1/ratio) and each final drive its
    path's dog-teeth torque (k = 1) as T_load = sqrt((k T)**2 + T_idle**2), T from the path's torque balance
    (`path_torque`), sample by sample through the tip and the rattle; the loss is the element's law at that load
    (GearMeshFriction.torque of the record's element); the idler meshes keep their idle torque."""
    res = run(scenario, 1.0)
    m = _MODELS[scenario, 1.0, T_END, True, True]
    loaded = bl.transmitted_loads_15dof()
    assert set(loaded) == {f"mesh{g}" for g in held().values()} | {"final_drive1", "final_drive2"}
    for k, g in held().items():
        r = TR.gearbox.ratio(g)
        for name, T, k_in, own in ((f"mesh{g}", path_torque(res, k, "mesh"), 1 / r, f"mesh{g}"),
                                   (f"final_drive{k}", path_torque(res, k, "teeth"), 1.0, f"sync{k}")):
            assert loaded[name][0] == k and loaded[name][1] == pytest.approx(k_in, rel=1e-12), name
            # the signal is the element's own torque (drive positive) and the balance says it is what passes
            sig = np.asarray(res[f"{own}.tau_transmitted"])
            assert np.max(np.abs(sig - T)) < 1e-6 * np.max(np.abs(T)), name
            spec = DRAG.specs()[name]
            want = np.hypot(k_in * T, spec.T_idle)
            got = np.asarray(res[f"drag_{name}.T_load"])
            assert isinstance(m.components[f"drag_{name}"], GearMeshFrictionTransmitted)
            assert np.max(np.abs(got - want)) < 1e-6 * np.max(want), name
            assert np.max(got) > 20 * spec.T_idle or k != engaged()[0], name
            # the loss law at the load (five samples through the run)
            e = DRAG.elements()[name]
            w = np.asarray(res[f"drag_{name}.w_rel"])
            for i in np.linspace(0, len(w) - 1, 5).astype(int):
                assert res[f"drag_{name}.tau"][i] == pytest.approx(
                    float(e.torque(w[i], T_oil=DRAG.T_oil, T_load=float(got[i]))), rel=1e-9), name
    for spec in DRAG.meshes:
        if spec.name not in loaded:
            assert type(m.components[f"drag_{spec.name}"]) is not GearMeshFrictionTransmitted
    # the engaged path's loads reverse with the flank: the tip-in starts on the coast flank, the tip-out on the
    # drive flank, and the other flank is reached after the tip
    k, g = engaged()
    T = path_torque(res, k, "mesh")
    before, after = res.t < REC.t_tip, res.t > REC.t_tip + REC.tip_duration
    s = 1 if scenario == "tip_out" else -1
    assert np.all(s * T[before] > 0) and np.median(s * T[after]) < 0


@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_loads_before_the_tip_are_the_operating_point(scenario):
    """Before the tip (quasi-static): the engaged gear's mesh and final drive carry `state_operating_point` of the
    tips' state at the start's net engine torque (the path's torque balance at the pinion: the engine torque
    less the clutch side's inertia and drag torques), the idle path's mesh and final drive the idle path's own
    drag and inertia torque (a few N m, near the idle floor); all constant until the tip, and equal to the
    quasi-static start's own loads."""
    res = run(scenario, 1.0)
    k, g = engaged()
    idle_k, idle_g = 3 - k, held()[3 - k]
    before = res.t < REC.t_tip - 1e-9
    qs = bl.quasi_static_15dof(scenario)
    T_net = path_torque(res, k, "mesh")[before] / TR.gearbox.ratio(g)
    # quasi-static: only the engine map's drift along the changing speed moves it (measured: 0.06 N m of the
    # tip-in's coast torque, 0.5 N m of the tip-out's 70 N m)
    assert np.ptp(T_net) < 0.01 * abs(T_net[0]) + 0.1
    idx = np.linspace(0, before.sum() - 1, 12).astype(int)
    for name in (f"mesh{g}", f"final_drive{k}"):
        got = np.asarray(res[f"drag_{name}.T_load"])[before]
        for i in idx:
            _, loads = state_operating_point(bl.state_15dof(), engine_torque=float(T_net[i]))
            want = math.hypot(loads[name]["T_load"], DRAG.specs()[name].T_idle)
            assert got[i] == pytest.approx(want, rel=2e-3), name
        assert got[0] == pytest.approx(qs["mesh_loads"][name], rel=1e-4), name
    for name in (f"mesh{idle_g}", f"final_drive{idle_k}"):
        assert name not in loads
        got = np.asarray(res[f"drag_{name}.T_load"])[before]
        assert DRAG.specs()[name].T_idle < got[0] < 3.0, name
        assert got[0] == pytest.approx(qs["mesh_loads"][name], rel=1e-4), name
    # the static option's 50 N m engine torque is not what the tips transmit (coast before the tip-in, the
    # high throttle before the tip-out)
    assert abs(abs(T_net[0]) - TR.engine_torque) > 10


@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_loads_fall_to_idle_in_the_gap(scenario):
    """While a contact is in its gap it transmits nothing: the held gear's mesh friction and (dog teeth in their
    gap) the final drive fall to the idle floor T_idle exactly. The dog teeth meanwhile pass the free gear's
    inertia torque while its mesh is in the gap (tens of N m): loading the mesh by them would not unload it."""
    res = run(scenario, 1.0)
    for k, g in held().items():
        for element, name in ((f"mesh{g}.backlash", f"mesh{g}"), (f"sync{k}", f"final_drive{k}")):
            gap = bl.contact_state(res, element) == 0
            inside = gap & (np.abs(np.abs(res[f"{element}.phi_rel"] - res.params[f"{element.split('.')[0]}.phi_rel0"])
                                   - res.params[f"{element.split('.')[0]}.b"] / 2) > 1e-6 * res.params[
                                       f"{element.split('.')[0]}.b"])
            assert inside.sum() > 20, element
            idle = DRAG.specs()[name].T_idle
            assert np.allclose(res[f"drag_{name}.T_load"][inside], idle, rtol=1e-12, atol=0), name
    k, g = engaged()
    gap = bl.contact_state(res, f"mesh{g}.backlash") == 0
    assert np.max(np.abs(res[f"sync{k}.tau_transmitted"][gap])) > 5.0


@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_transmitted_against_static_loads(scenario):
    """`mesh_load_comparison`: the static option keeps `state_operating_point`'s constant loads (the record's 50 N m
    engine torque on mesh 2, 109 N m on final drive 2), the transmitted one starts at the quasi-static start's
    own loads; both runs balance their energy; over these 0.8 s the transmitted loads take more mesh-friction
    energy (measured 1.37 x at tip-in, 1.16 x at tip-out: at high throttle the engaged path transmits more than
    the static 50 N m) and leave the clunk and the impact torques within a few per cent."""
    rows = bl.mesh_load_comparison(scenario, t_end=T_END)
    _, loads = state_operating_point(bl.state_15dof())
    k, g = engaged()
    qs = bl.quasi_static_15dof(scenario)
    assert rows[f"load of mesh{g} at the start"][1] == pytest.approx(loads[f"mesh{g}"]["T_load"], rel=1e-12)
    assert rows[f"peak load of mesh{g}"][1] == pytest.approx(loads[f"mesh{g}"]["T_load"], rel=1e-12)
    assert rows[f"load of final_drive{k} at the start"][1] == pytest.approx(loads[f"final_drive{k}"]["T_load"],
                                                                             rel=1e-12)
    assert rows[f"load of mesh{g} at the start"][0] == pytest.approx(qs["mesh_loads"][f"mesh{g}"], rel=1e-4)
    t_mesh, s_mesh, _ = rows["mesh friction energy"]
    assert t_mesh > 1.1 * s_mesh
    for label in ("clunk: peak driveline torque rate", f"impact torque mesh{g}.backlash", f"impact torque sync{k}"):
        a, b, _ = rows[label]
        assert a == pytest.approx(b, rel=0.03), label
    a, b, _ = rows["energy residual"]
    assert abs(a) < 1e-3 and abs(b) < 1e-3


# -- shuffle -------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def free_vibration():
    """Lowest oscillatory mode [Hz] of the free-vibration model of the tips' state (no drag; the rigid meshes
    and synchroniser springs of dct_powertrain_15dof.model)."""
    state = bl.state_15dof()
    assert state == "2nd_c2_sync1_3rd"
    return lowest_mode(ac.compile_model(d15.model(state=state, drag=False)), modes=d15.modes_of(state))


@pytest.mark.parametrize("scenario, backlash", [("tip_in", 1.0), ("tip_out", 1.0), ("tip_out", None)])
def test_shuffle_frequency_is_the_lowest_mode_of_the_free_vibration_model(scenario, backlash, free_vibration):
    assert 2.0 < free_vibration < 10.0                 # dct_physics.md 2.3 plausibility band
    fit = bl.shuffle(run(scenario, backlash, t_end=REC.t_end), REC.t_tip + REC.tip_duration + 0.05)
    tol = 0.003 if backlash is None else 0.015        # the contacts reopen in the first shuffle swings
    assert fit["frequency"] == pytest.approx(free_vibration, rel=tol)
    assert 0 < fit["damping ratio"] < 0.2
    assert bl.free_vibration_shuffle() == pytest.approx(free_vibration, rel=1e-9)


# -- errors ----------------------------------------------------------------------------------------------------------
def test_typed_errors():
    with pytest.raises(ModelError, match="plant"):
        bl.model(plant="7dof")
    with pytest.raises(ModelError, match="mesh_loads.*dynamic"):
        bl.model(plant="15dof", mesh_loads="dynamic")
    with pytest.raises(ModelError, match="mesh_loads.*plant='15dof'"):
        bl.model(mesh_loads="transmitted")
    with pytest.raises(ModelError, match="mesh_loads.*drag=True"):
        bl.initial_state(plant="15dof", drag=False, mesh_loads="static")
    with pytest.raises(ModelError, match="shift"):
        bl.model(scenario="shift", plant="15dof")
    with pytest.raises(ModelError, match="meshes"):
        bl.model(meshes=False)
    with pytest.raises(ModelError, match="backlash"):
        m = ac.Model("x")
        d15.add_plant(m, TR, None, backlash={2: {"gear": 3, "dog": {}}}, clutch_forces={1: 1.0, 2: 0.0})
    with pytest.raises(ModelError, match="couple"):
        d15.add_plant(ac.Model("y"), TR, None, backlash={2: {"gear": 2, "dog": {}}})
    with pytest.raises(ModelError, match="couple"):
        d15.add_plant(ac.Model("z"), TR, None, backlash={1: {"gear": 3, "dog": {}}, 2: {"gear": 2, "dog": None}})
