"""Gear-mesh and dog-tooth backlash in the lumped DCT powertrain (acausal.models.dct_backlash) against
independent checks.

Checks: with zero backlash the model reproduces the plain model with the rigid gearbox (to the solver tolerance
while the powertrain is quasi-static, and afterwards within the phase drift the contacts' extra compliance
causes, bounded from the hand-derived shift of the shuffle frequency); with backlash, every contact of the
engaged path is lost near the instant the plain model's path torque changes sign and regained on the other
flank during tip-in and tip-out; the impact torque grows with the backlash size (zero and the record's three
sizes, 0.5, 1 and 2 x nominal; one compiled model through ac.sweep); the energy balance of every run (engine
work = kinetic, spring and potential energy change + dissipation), computed here from the record and the signals,
the full-length tip-in and tip-out without drag included; the shuffle frequency against the natural frequency of
the undamped lumped driveline written out here from the record; the 3-4 shift with backlash, and the full shift
against the plain shift (shift-quality metrics, lock-up speed, clunk); typed errors.

Drag (the default, drag=True, as dct_shift_control): every check above runs with the drag elements (the zero-
backlash comparison with drag on both sides, the energy balance with the drag elements' loss power); the idle
path's preload is checked against the torque balance of its hub written out here from the drag record's element
laws (the open clutch, bearings, idle meshes, nested shafts and free gears on that hub), which pushes it onto
the drive flank where without drag its inertia holds it on the coast flank; contact changes are located state
events (their instants appear twice in the result).
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.models import dct_backlash as bl
from acausal.models import dct_shift_control as sc
from acausal.models.dct_powertrain_4dof import reduced_4dof
from acausal.models.params.backlash import BACKLASH as REC, BacklashRecord
from acausal.models.params.drag import PLACEHOLDER_DRAG
from acausal.models.params.transmission import TRANSMISSION as TR

_RUNS = {}


def run(scenario, backlash, t_end=None, drag=True):
    """The runs of this module, simulated once.

    The tip-in and tip-out models with contacts (backlash 0 or 1, with or without drag) differ only in parameter
    values (the throttle levels, the contacts' b and flank offsets: runtime parameters), and the compile cache
    keys a model by its structure and name, not its values: every one is compiled under the name of
    `model(scenario='tip_out', backlash=1.0, drag=drag)` (the model `backlash_study` compiles), so that one
    compiled model serves all of them (one compilation instead of four). The run is then what
    `bl.simulate` does: the model's own parameter values (`test_runs_carry_their_own_parameter_values`), its
    quasi-static x0, bl.SOLVER. The shift and the plain models are compiled under their own names."""
    key = (scenario, backlash, t_end, drag)
    if key not in _RUNS:
        kw = {} if t_end is None else {"t_end": t_end}
        if scenario == "shift" or backlash is None:
            _RUNS[key] = bl.simulate(scenario, backlash=backlash, drag=drag, **kw)
        else:
            shared = bl.model(scenario="tip_out", backlash=1.0, drag=drag).name
            cm = ac.compile_model(bl.model(scenario=scenario, backlash=backlash, drag=drag, name=shared))
            _RUNS[key] = ac.simulate(cm, bl.t_end_of(scenario) if t_end is None else t_end,
                                     x0=bl.initial_state(scenario, backlash=backlash, drag=drag), **bl.SOLVER)
    return _RUNS[key]


def drag_losses(res):
    """Loss power [W] of the drag elements of the record in the run, and their number."""
    names = [f"drag_{n}.loss_power" for n in PLACEHOLDER_DRAG.specs() if f"drag_{n}.loss_power" in res]
    return (sum(res[n] for n in names) if names else 0.0 * res.t), len(names)


def on_grid(res, name, grid):
    u, i = np.unique(res.t, return_index=True)
    return np.interp(grid, u, res[name][i])


def integral(t, y):
    return float(np.sum(np.diff(t) * 0.5 * (y[1:] + y[:-1])))


# -- the plant written out from the record ---------------------------------------------------------------------------
def gears_of(scenario):
    """(odd gear, even gear, engaged clutch) of a scenario."""
    if scenario == "shift":
        return 3, 4, 1
    g = REC.gear
    return (g + 1, g, 2) if g % 2 == 0 else (g, g + 1, 1)


def plant(scenario):
    odd, even, k = gears_of(scenario)
    p = reduced_4dof(TR, gear_odd=odd, gear_even=even)
    gb, v = TR.gearbox, TR.vehicle
    c_shaft = 1 / (1 / (2 * gb.c_half_shaft) + 1 / (2 * v.c_tyre_sidewall))   # half shafts + sidewalls
    return p, c_shaft, k


def energy_residual(res, scenario, with_contacts):
    """(engine work, stored change, dissipated) [J] from the record's inertias and springs."""
    p, c_shaft, _ = plant(scenario)
    gb, v = TR.gearbox, TR.vehicle
    J = {"engine": TR.engine.J + TR.dmf.J_primary, "clutch_drum": TR.dmf.J_secondary + TR.clutches.J_drum,
         "output": p.J_output, "wheels": 2 * (v.J_wheel_hub + v.J_tyre)}
    if with_contacts:
        J.update({"hub1": p.J_hub1 - gb.J_gear / p.ratio1 ** 2, "hub2": p.J_hub2 - gb.J_gear / p.ratio2 ** 2,
                  "idler1": gb.J_gear, "idler2": gb.J_gear})
    else:
        J.update({"hub1": p.J_hub1, "hub2": p.J_hub2})
    kin = sum(0.5 * j * res[f"{n}.w"] ** 2 for n, j in J.items()) + 0.5 * v.mass * res["vehicle.v"] ** 2
    pot = (0.5 * TR.dmf.c * res["dmf.phi_rel"] ** 2 + 0.5 * c_shaft * res["driveline.phi_rel"] ** 2
           + 0.5 * 2 * v.c_tyre * res["vehicle.phi_tyre"] ** 2 + v.mass * v.g * math.sin(v.grade) * res["vehicle.x"])
    loss = sum(res[f"{n}.loss_power"] for n in ("clutch1", "clutch2", "dmf", "driveline", "vehicle"))
    if with_contacts:
        for k, g in ((1, p.gears[0]), (2, p.gears[1])):
            for elem, pre, c in ((f"path{k}.backlash", f"path{k}", REC.c_mesh(g, TR)),
                                 (f"dog{k}", f"dog{k}", REC.c_dog)):
                b, off = res.params[f"{pre}.b"], res.params[f"{pre}.phi_rel0"]
                D = res[f"{elem}.phi_rel"] - off
                pot = pot + 0.5 * c * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
                loss = loss + res[f"{elem}.loss_power"]
    loss = loss + drag_losses(res)[0]
    work = integral(res.t, res["engine_source.tau"] * res["engine.w"])
    return work, float((kin[-1] + pot[-1]) - (kin[0] + pot[0])), integral(res.t, loss)


def chain_frequency(scenario, contacts):
    """Lowest nonzero natural frequency [Hz] of the undamped chain in the wheel coordinate: engine -(DMF)- drum and
    engaged hub [-(mesh)- idler -(dog teeth)-] output with the idle path -(half shafts)- wheels -(tyres)- body."""
    p, c_shaft, k = plant(scenario)
    gb, v = TR.gearbox, TR.vehicle
    r = p.ratio1 if k == 1 else p.ratio2
    r_idle = p.ratio2 if k == 1 else p.ratio1
    J_hub = (p.J_hub1 if k == 1 else p.J_hub2) - gb.J_gear / r ** 2
    J_idle = (p.J_hub2 if k == 1 else p.J_hub1) * r_idle ** 2
    i = r * p.final_drive                               # engine speed / wheel speed
    fd2 = p.final_drive ** 2
    m = [p.J_engine * i ** 2, (p.J_drum + J_hub) * i ** 2]
    c = [TR.dmf.c * i ** 2]
    if contacts:
        g = p.gears[k - 1]                              # the engaged gear
        m += [gb.J_gear * fd2, (p.J_output + J_idle) * fd2]
        c += [REC.c_mesh(g, TR) * fd2, REC.c_dog * fd2]
    else:
        m[-1] += (gb.J_gear + p.J_output + J_idle) * fd2
    m += [2 * (v.J_wheel_hub + v.J_tyre), v.mass * v.tyre_radius ** 2]
    c += [c_shaft, 2 * v.c_tyre]
    K = np.zeros((len(m), len(m)))
    for j, cj in enumerate(c):
        K[j, j] += cj
        K[j + 1, j + 1] += cj
        K[j, j + 1] -= cj
        K[j + 1, j] -= cj
    w2 = np.sort(np.linalg.eigvalsh(np.diag(np.array(m) ** -0.5) @ K @ np.diag(np.array(m) ** -0.5)))
    assert abs(w2[0]) < 1e-6 * w2[1]                    # the rigid-body mode
    return math.sqrt(w2[1]) / (2 * math.pi)


def engaged_elements(scenario):
    k = 1 if scenario == "shift" else gears_of(scenario)[2]
    return (f"path{k}.backlash", f"dog{k}")


# -- zero backlash = the plain model ---------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_zero_backlash_reproduces_the_plain_model(scenario):
    plain, zero = run(scenario, None, 0.7), run(scenario, 0.0, 0.7)
    names = ("engine.w", "clutch_drum.w", "output.w", "wheels.w", "vehicle.v", "driveline.tau", "dmf.tau")
    # quasi-static before the tip: the same trajectories to the solver tolerance
    before = np.linspace(0.0, REC.t_tip, 201)
    for n in names:
        a, b = on_grid(plain, n, before), on_grid(zero, n, before)
        assert np.max(np.abs(a - b)) <= 1e-5 * np.max(np.abs(a)), n
    # after it the only difference is the contacts' compliance: the shuffle runs slower by df, a phase drift
    # 2 pi df (t - t_tip) of an oscillation of at most the peak-to-peak amplitude of the plain run
    grid = np.linspace(0.0, 0.7, 1401)
    df = chain_frequency(scenario, False) - chain_frequency(scenario, True)
    assert 0 < df < 0.01 * chain_frequency(scenario, False)
    drift = 2 * math.pi * df * (0.7 - REC.t_tip)
    for n in names:
        a, b = on_grid(plain, n, grid), on_grid(zero, n, grid)
        bound = drift * np.ptp(a[grid > REC.t_tip]) + 1e-5 * np.max(np.abs(a))
        assert np.max(np.abs(a - b)) <= bound, n
    # a zero-width dead zone never opens
    for e in bl.CONTACTS:
        assert not bl.contact_events(zero, e).losses


# -- contact loss and regain -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario, final_flank", [("tip_in", 1), ("tip_out", -1)])
def test_contact_is_lost_and_regained(scenario, final_flank):
    res, plain = run(scenario, 1.0), run(scenario, None, 0.7)
    k = gears_of(scenario)[2]
    # the plain model's path torque changes sign (drive direction tau < 0) at t_rev
    tau = plain[f"path{k}.flange_b.tau"]
    flip = np.flatnonzero((np.sign(tau[1:]) != np.sign(tau[:-1])) & (plain.t[1:] > REC.t_tip))
    t_rev = plain.t[flip[0] + 1]
    for e in engaged_elements(scenario):
        ev = bl.contact_events(res, e)
        assert ev.losses and ev.regains, e
        assert min(ev.losses) > REC.t_tip                # quasi-static start: in contact until the tip
        # the first loss comes when the smooth torque reverses (within the first traverse of the gap)
        assert abs(ev.losses[0] - t_rev) < 0.02, (e, ev.losses[0], t_rev)
        state = bl.contact_state(res, e)
        assert state[0] == -final_flank
        # the first landing on the new flank, after the gap was traversed; the shuffle may reopen the contact
        # later (at tip-out it swings the driveline torque through zero), but every loss is followed by a regain
        t_land = bl.landing(res, e, REC.t_tip)
        assert t_land > ev.losses[0]
        # the landing is a located event: the last sample of its instant holds the state after it
        assert state[np.searchsorted(res.t, t_land, side="right") - 1] == final_flank
        assert final_flank in ev.regained_flank
        assert len(ev.regains) in (len(ev.losses), len(ev.losses) - 1)
    # the clunk: the impacts raise the peak rate of the driveline torque over the rigid gearbox's
    assert bl.clunk(res, REC.t_tip)["peak driveline rate"] > 1.3 * bl.clunk(plain, REC.t_tip)["peak driveline rate"]


# -- impact torque against backlash size ----------------------------------------------------------------------------
def test_impact_torque_grows_with_backlash():
    """The record's three sizes (0.5, 1 and 2 x nominal) through one sweep, with the zero-backlash run as the
    first point of the growth."""
    sizes = (0.5, 1.0, 2.0)

    def residual(res):
        work, stored, lost = energy_residual(res, "tip_out", True)
        return (work - stored - lost) / (abs(work) + abs(stored) + lost)
    sw, df = bl.backlash_study("tip_out", sizes, t_end=0.45, metrics={"own residual": residual})
    assert not sw.failures
    assert np.all(np.abs(df["own residual"]) <= 2e-6)         # the energy balance of every case
    zero = run("tip_out", 0.0, 0.7)
    for e in engaged_elements("tip_out"):
        impacts = list(df[f"impact {e}"])
        assert all(b > a for a, b in zip(impacts, impacts[1:])), (e, impacts)
        assert impacts[0] > bl.impact_torque(zero, e, REC.t_tip)
    # one compiled model with b as a runtime parameter: the nominal case is the direct run with backlash=1
    nominal = run("tip_out", 1.0)
    i = sizes.index(1.0)
    for e in bl.CONTACTS:
        assert df[f"impact {e}"][i] == pytest.approx(bl.impact_torque(nominal, e, REC.t_tip), rel=1e-3)
    rates = [bl.clunk(zero, REC.t_tip)["peak driveline rate"]] + list(df["clunk rate"])
    assert all(b > a for a, b in zip(rates, rates[1:])), rates


# -- energy balance of every run -------------------------------------------------------------------------------------
# the backlash runs at full length, with drag and without; the plain and zero-backlash runs up to 0.7 s
@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
@pytest.mark.parametrize("backlash, drag", [(None, True), (0.0, True), (1.0, True), (1.0, False)])
def test_energy_balance(scenario, backlash, drag):
    res = run(scenario, backlash, drag=drag) if backlash == 1.0 else run(scenario, backlash, 0.7)
    work, stored, lost = energy_residual(res, scenario, backlash is not None)
    scale = abs(work) + abs(stored) + lost
    assert lost > 0
    power, n = drag_losses(res)
    if drag:
        # every element of the record but the pre-selected gears' needle bearings; each dissipates
        assert n == len(PLACEHOLDER_DRAG.specs()) - 2
        assert np.all(power >= 0) and integral(res.t, power) > 0
    else:
        assert n == 0
    # 2e-6 of the energy turnover (about 0.07 J) is below the contacts' dissipation in a tip (0.2-0.7 J): a
    # balance that left it out would fail
    assert abs(work - stored - lost) <= 2e-6 * scale, (work, stored, lost)
    own = bl.energy_balance(res, scenario, backlash=backlash)
    assert own["residual"] == pytest.approx(work - stored - lost, abs=2e-6 * scale)
    assert own["drag"] == pytest.approx(integral(res.t, power), rel=1e-12, abs=1e-12)


# -- shuffle frequency -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_shuffle_frequency_is_the_first_driveline_mode(scenario):
    t_from = REC.t_tip + REC.tip_duration + 0.05
    with_bl = bl.shuffle(run(scenario, 1.0), t_from)
    f_closed = chain_frequency(scenario, True)
    assert 2.0 < f_closed < 10.0                         # dct_physics.md 2.3 plausibility band
    assert with_bl["frequency"] == pytest.approx(f_closed, rel=0.01)
    assert 0 < with_bl["damping ratio"] < 0.2
    assert bl.closed_form_shuffle(scenario) == pytest.approx(f_closed, rel=1e-9)
    assert bl.closed_form_shuffle(scenario, contacts=False) == pytest.approx(chain_frequency(scenario, False),
                                                                             rel=1e-9)


# -- the shift with backlash -----------------------------------------------------------------------------------------
def test_shift_without_drag_changes_the_oncoming_flank():
    s = sc.ShiftSettings()
    res = run("shift", 1.0, 0.5, drag=False)
    # the on-coming path (2) is carried by the output before the shift (coast flank) and drives after the
    # torque phase: its mesh and dog teeth cross their gaps in the torque phase
    for e in ("path2.backlash", "dog2"):
        state = bl.contact_state(res, e)
        assert state[0] == -1 and state[-1] == 1, e
        t_land = bl.landing(res, e, 0.0)
        assert s.t_shift - 0.05 < t_land < s.t_shift + s.torque_phase, (e, t_land)
    # the engaged path drives until the hand-over
    assert bl.contact_state(res, "path1.backlash")[0] == 1
    work, stored, lost = energy_residual(res, "shift", True)
    assert abs(work - stored - lost) <= 2e-6 * (abs(work) + abs(stored) + lost)


def test_shift_with_drag_the_open_clutch_preloads_the_idle_path():
    s = sc.ShiftSettings()
    res = run("shift", 1.0, 0.6)
    # before the shift the drum (3rd gear) turns faster than hub 2 (4th gear): the open clutch's drag pushes the
    # on-coming path onto its drive flank, where it stays while it takes over the torque (no gap to cross)
    early = res.t < s.t_shift - s.t_prep
    assert np.all(res["clutch_drum.w"][early] > res["hub2.w"][early])
    for e in ("path2.backlash", "dog2"):
        assert np.all(bl.contact_state(res, e) == 1), e
        assert not bl.contact_events(res, e).losses
    # after the hand-over hub 1 (3rd gear) is faster than the drum (4th): its clutch's drag now brakes the
    # off-going path, which lands on its coast flank after the torque phase
    assert res["hub1.w"][-1] > res["clutch_drum.w"][-1]
    for e in ("path1.backlash", "dog1"):
        state = bl.contact_state(res, e)
        assert state[0] == 1 and state[-1] == -1, e
        assert s.t_shift + 0.5 * s.torque_phase < bl.landing(res, e, 0.0) < s.t_shift + s.torque_phase + 0.05, e
    work, stored, lost = energy_residual(res, "shift", True)
    assert abs(work - stored - lost) <= 2e-6 * (abs(work) + abs(stored) + lost)
    # the drag elements at t = 0 dissipate what dct_shift_control's rigid-gearbox drag power gives at these speeds
    power, n = drag_losses(res)
    assert n == len(sc.drag_names("3-4"))
    assert power[0] == pytest.approx(sc.drag_loss_power("3-4", res["clutch_drum.w"][0], res["output.w"][0]),
                                     rel=1e-9)


# -- drag on the idle path -------------------------------------------------------------------------------------------
def idle_hub_drag(res, i, k, gears):
    """Drag torque [N m] on hub k (forward positive) at sample i, from the drag record's element laws: the open
    clutch (against the drum), its input shaft's bearings and pinion meshes, the nested shafts (hub1 - hub2) and
    the free idler gears of its path (needle bearing against the output, churning; at w_hub / r_g, reflected by
    1 / r_g); the pre-selected gears' needle bearings are not in the model."""
    w = {"drum": res["clutch_drum.w"][i], "hub1": res["hub1.w"][i], "hub2": res["hub2.w"][i],
         "output": res["output.w"][i], "housing": 0.0}
    w.update({"input_odd": w["hub1"], "input_even": w["hub2"], "output1": w["output"], "output2": w["output"],
              "carrier": w["output"] / TR.gearbox.final_drive})
    on_hub = {f"hub{k}": 1.0, "input_odd" if k == 1 else "input_even": 1.0}
    for g in range(1, 7):
        w[f"gear{g}"] = w[f"hub{1 if g % 2 else 2}"] / TR.gearbox.ratio(g)
        if g % 2 == k % 2 and g not in gears:
            on_hub[f"gear{g}"] = 1.0 / TR.gearbox.ratio(g)
    total = 0.0
    for name, e in PLACEHOLDER_DRAG.elements().items():
        if name in {f"needle_gear{g}" for g in gears}:
            continue
        body, against = PLACEHOLDER_DRAG.location(name)
        tau = e.torque(w[body] - w[against])
        total += -tau * on_hub.get(body, 0.0) + tau * on_hub.get(against, 0.0)
    return total


@pytest.mark.parametrize("scenario", ["tip_in", "tip_out"])
def test_the_drag_preloads_the_idle_path(scenario):
    """Before the tip: the idle path's mesh torque is its hub's balance r (Q_drag - J_hub r a_out) (hub inertia
    without the engaged idler, a_out from the run), and the drag puts it on the drive flank. Without drag the run
    stops at the tip (everything checked here is before it; test_energy_balance checks the full-length no-drag
    runs), and its energy balance up to the tip is checked here."""
    odd, even, k = gears_of(scenario)
    idle = 3 - k
    p, _, _ = plant(scenario)
    r = p.ratio1 if idle == 1 else p.ratio2
    J_hub = (p.J_hub1 if idle == 1 else p.J_hub2) - TR.gearbox.J_gear / r ** 2
    for drag in (True, False):
        res = run(scenario, 1.0, drag=drag) if drag else run(scenario, 1.0, REC.t_tip, drag=False)
        if not drag:
            work, stored, lost = energy_residual(res, scenario, True)
            assert lost > 0
            assert abs(work - stored - lost) <= 2e-6 * (abs(work) + abs(stored) + lost), (work, stored, lost)
        i = int(np.searchsorted(res.t, 0.1))
        a_out = (res["output.w"][i + 1] - res["output.w"][i - 1]) / (res.t[i + 1] - res.t[i - 1])
        Q = idle_hub_drag(res, i, idle, (odd, even)) if drag else 0.0
        expect = r * (Q - J_hub * r * a_out)
        tau = -res[f"path{idle}.backlash.tau"][i]
        assert tau == pytest.approx(expect, rel=2e-3, abs=1e-3), (drag, tau, expect)
        before = res.t < REC.t_tip
        for e in (f"path{idle}.backlash", f"dog{idle}"):
            assert np.all(bl.contact_state(res, e)[before] == np.sign(expect)), (drag, e)
        if drag:
            assert expect > 0                   # the open clutch (drum faster than the idle hub) drives it
    # tip-out starts at full throttle, accelerating: without drag the idle path's inertia loads its coast flank
    if scenario == "tip_out":
        assert bl.contact_state(run(scenario, 1.0, REC.t_tip, drag=False), f"dog{idle}")[0] == -1


def test_runs_carry_their_own_parameter_values():
    """The runs that share one compiled model (`run`) hold their own model's values: every runtime parameter of
    the run equals what `bl.model(scenario, backlash, drag)` gives it, and the throttle levels and the contacts'
    b and flank offsets differ between them (else this could not tell them apart)."""
    from acausal.compiler.flatten import parameter_values
    cases = [("tip_in", 0.0, 0.7, True), ("tip_out", 0.0, 0.7, True), ("tip_in", 1.0, None, True),
             ("tip_out", 1.0, None, True), ("tip_in", 1.0, REC.t_tip, False), ("tip_out", 1.0, REC.t_tip, False)]
    seen = []
    for scenario, backlash, t_end, drag in cases:
        res = run(scenario, backlash, t_end, drag=drag)
        own = {k: v for k, (v, _) in parameter_values(bl.model(scenario=scenario, backlash=backlash,
                                                                 drag=drag)).items() if isinstance(v, float)}
        assert "path1.b" in res.params and "throttle.u0" in res.params
        for k, v in own.items():
            if k in res.params:
                assert res.params[k] == v, (scenario, backlash, drag, k)
        assert (res.params["throttle.u0"], res.params["throttle.u1"]) == bl.throttles(scenario)
        want = bl.backlash_params(backlash, scenario, drag=drag)
        assert {k: res.params[k] for k in want} == want
        seen.append((drag, tuple(res.params[k] for k in ("throttle.u0", *sorted(want)))))
    assert len(set(seen)) == len(seen)              # distinct within each compiled model (drag, no drag)


def test_contact_changes_are_located_events():
    res = run("tip_in", 1.0)
    events = set(res.t[1:][np.diff(res.t) == 0])          # instants held twice: the located events
    assert res.stats["n_events"] == 0                     # ElastoBacklash has no modes: none in res.events
    for e in bl.CONTACTS:
        ev = bl.contact_events(res, e)
        assert ev.losses, e
        assert set(ev.losses) <= events and set(ev.regains) <= events, e


def test_full_shift_with_backlash_against_the_plain_shift():
    plain, res = run("shift", None), run("shift", 1.0)
    for r, contacts in ((plain, False), (res, True)):
        work, stored, lost = energy_residual(r, "shift", contacts)
        # 5e-6: the plain shift's own residual is 1.1e-6 of its turnover (its clutch events)
        assert abs(work - stored - lost) <= 5e-6 * (abs(work) + abs(stored) + lost)
    q0, q1 = sc.metrics(plain, "3-4"), sc.metrics(res, "3-4")
    assert q1.shift_time == pytest.approx(q0.shift_time, abs=0.01)
    assert q1.output_torque_post == pytest.approx(q0.output_torque_post, rel=0.01)
    # lock-up speed: engine = output shaft x the new ratio, through the contacts
    p, _, _ = plant("shift")
    assert res["engine.w"][-1] == pytest.approx(res["output.w"][-1] * p.ratio2, rel=1e-3)
    # the clunk: the contacts raise the peak torque rate of the driveline over the plain shift
    t0 = sc.ShiftSettings().t_shift
    assert bl.clunk(res, t0)["peak driveline rate"] > bl.clunk(plain, t0)["peak driveline rate"]


# -- typed errors ----------------------------------------------------------------------------------------------------
def test_typed_errors():
    with pytest.raises(ac.ModelError, match="scenario 'tipin'"):
        bl.model(scenario="tipin")
    for bad in (-0.5, float("nan"), "big", True):
        with pytest.raises(ac.ParameterError, match="backlash"):
            bl.model(scenario="tip_in", backlash=bad)
    with pytest.raises(ac.ParameterError, match="backlash"):
        bl.backlash_params(-1.0)
    with pytest.raises(ac.ParameterError, match="mesh_clearance"):
        BacklashRecord(mesh_clearance=-1e-4)
    with pytest.raises(ac.ParameterError, match="throttle_high"):
        BacklashRecord(throttle_high=1.5)
    with pytest.raises(ac.ParameterError, match="gear = 7"):
        BacklashRecord(gear=7)
    with pytest.raises(ac.ModelError, match="scenario"):
        bl.main(["--scenario", "kick", "--out", "unused"])
    with pytest.raises(ac.ParameterError, match="duration"):
        ac.compile_model(_ramp_model(duration=0.0))
    with pytest.raises(ac.ModelError, match="drag = 'yes'"):
        bl.model(scenario="tip_in", drag="yes")
    with pytest.raises(ac.ModelError, match="gearbox"):
        sc.model(shift="3-4", gearbox="backlash")


def test_churning_of_a_preselected_gear_acts_on_its_idler():
    """In 1st gear the record's churning gear 1 is the engaged idler (between the mesh and the dog teeth): its
    churning turns with idler 1, not at hub 1 / r_1, which differs from it while the mesh deflects."""
    rec = BacklashRecord(gear=1)
    res = bl.simulate("tip_in", backlash=1.0, rec=rec, t_end=0.35)
    w_idler, w_hub = res["idler1.w"], res["hub1.w"] / TR.gearbox.ratio(1)
    assert np.max(np.abs(res["drag_churn_gear1.w_rel"] - w_idler)) <= 1e-9 * np.max(np.abs(w_idler))
    assert np.max(np.abs(w_hub - w_idler)) > 1e-4 * np.max(np.abs(w_idler))   # the mesh opens after the tip
    assert "drag_ratio_gear1.flange_a.tau" not in res                        # no ideal gear from hub 1
    assert np.all(res["drag_churn_gear1.loss_power"] >= 0)


def _ramp_model(duration):
    from acausal.library.rotational import Inertia, Torque
    m = ac.Model("ramp")
    ramp = m.add(bl.CosineRamp("ramp", u0=0.0, u1=1.0, t0=0.1, duration=duration))
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(ramp.y, src.tau)
    m.connect(src.flange, j.flange_a)
    return m


def test_cosine_ramp_is_the_profile_of_8_2():
    cm = ac.compile_model(_ramp_model(0.2))
    res = ac.simulate(cm, 0.5, x0={"j.w": 0.0}, t_eval=np.linspace(0, 0.5, 51))
    tt = res.t
    expect = np.where(tt < 0.1, 0.0, np.where(tt < 0.3, 0.5 * (1 - np.cos(np.pi * (tt - 0.1) / 0.2)), 1.0))
    assert np.allclose(res["ramp.y"], expect, atol=1e-12)
    # w = integral of the ramp: 0.1 (half the ramp's duration at mean 1/2) + (t - 0.3) after it
    assert res["j.w"][-1] == pytest.approx(0.1 + 0.2, rel=1e-5)
