"""15-DOF shift with mesh backlash (acausal.models.dct_shift_15dof, `model(backlash=...)`, Walker thesis ch. 11)
against independent checks.

Runs: the 3-4 power-on upshift ('shift': both gears engaged, the chapter 9 controller hands clutch 1 over to
clutch 2) without backlash and with the meshes of gears 3 and 4 as BacklashGear contacts at 0, 1 and 2 x the
record's backlash (one compiled model: b and phi_rel0 are runtime parameters); the combined pre-selection and
shift with backlash.

Checks: `backlash=None` is the model without backlash (rigid meshes, no extra states); the start is in contact
and at rest relative (no contact change before the controller acts); with zero backlash the run follows the
model without backlash (from the same start) within the phase drift the meshes' compliance causes, measured by
the shift of the lowest mode of the two models (`ac.linearize`); with backlash the off-going mesh loses contact
when the plain model's off-going mesh torque changes sign (the off-going clutch releases) and lands on the
coast flank (after the upshift the output drives the off-going path against its open clutch's drag), the
on-coming mesh, preloaded on its drive flank by its open clutch's drag, takes over the drive without leaving
that flank; the impact torque grows with the backlash size; the energy balance of every run closes (contact
energy beyond the gap and the contacts' loss power included) to the tolerance of test_dct_shift_15dof;
after lock-up the engine runs at output speed x ratio; the report's backlash section and the CLI option; typed
errors. The combined run: the free gear 4's mesh loses contact, not before its synchroniser starts
synchronising; the off-going mesh loses contact; the energy balance closes.

Dog-tooth backlash (`model(dog_backlash=...)`, the Synchroniser's elasto-backlash teeth): the 3-4 shift with mesh
and dog backlash (the mesh model's compile: b_teeth is a run-time parameter) starts steady, on the flanks of the
teeth torques (found by hand from the mesh torques: the gear's inertia torque between them), and runs like the
mesh-only model until the first contact loss; the off-going teeth leave contact when the mesh-only model's
teeth torque changes sign and end on the coast flank, the on-coming teeth (preloaded on the drive flank by the
open clutch's drag) carry the drive after lock-up; every synchroniser balances its own teeth energy (the
released energy in its loss power); the energy balance closes; scale 0 is the model without dog backlash. The
combined 4-3 downshift with dog backlash, in two runs (dog backlash only with rigid meshes, the compiled model
of test_dct_shift_15dof's reduced downshift, up to 0.1 s after the torque phase; and the full run with mesh and
dog backlash, which adds the meshes' contacts and the report's contact summary): the pre-selecting synchroniser
engages before the hand-over, meshes at the gap centre and takes up the backlash onto the drive flank, the
off-going teeth rattle at the hand-over, lock-up at output speed x ratio, the energy balance closes.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.errors import ModelError, ParameterError
from acausal.library.rotational import IdealGear
from acausal.library.rotational.gears import BacklashGear
from acausal.models import dct_backlash as bl
from acausal.models import dct_shift_15dof as s15
from acausal.models.dct_shift_control import ShiftSettings
from acausal.models.params.backlash import BACKLASH as REC
from acausal.models.params.transmission import TRANSMISSION as TR

GB = TR.gearbox
SETTINGS = ShiftSettings()
SHIFT = "3-4"
MESH_A, MESH_B = "mesh3.backlash", "mesh4.backlash"
_RUNS = {}


def run(backlash, scenario="shift", dog=None, shift=SHIFT, t_end=None):
    """The runs of this module, simulated once (the backlash sizes share one compiled model per structure)."""
    key = (scenario, backlash, dog, shift, t_end)
    if key not in _RUNS:
        _RUNS[key] = s15.simulate(scenario, shift, sync_actuation="force", backlash=backlash, dog_backlash=dog,
                                  t_end=t_end)
    return _RUNS[key]


def plain_from_backlash_start():
    """The model without backlash started from the backlash model's start (its states less the meshes'): the
    same physical state, so that the two runs differ only by the meshes' compliance."""
    if "plain_same_start" not in _RUNS:
        m = s15.model(scenario="shift", shift=SHIFT, sync_actuation="force")
        x0 = {k: v for k, v in s15.initial_state("shift", SHIFT, backlash=0.0).items() if ".backlash." not in k}
        res = ac.simulate(ac.compile_model(m), s15.t_end_of("shift"), x0=x0, **s15.run_options())
        res.model = m
        _RUNS["plain_same_start"] = res
    return _RUNS["plain_same_start"]


def on_grid(res, y, grid):
    u, i = np.unique(res.t, return_index=True)
    return np.interp(grid, u, np.asarray(y)[i])


def lowest_mode(cm, op, params=None):
    ev = np.linalg.eigvals(ac.linearize(cm, op, params=params).A)
    osc = ev[ev.imag > 1e-6]
    return float(np.min(np.abs(osc))) / (2 * math.pi)


# -- the option ---------------------------------------------------------------------------------------------------
def test_default_has_rigid_meshes_and_the_option_adds_the_two_contacts():
    plain = s15.model(scenario="shift", shift=SHIFT)
    assert not any(isinstance(c, BacklashGear) for c in plain.components.values())
    assert all(isinstance(plain.components[f"mesh{g}"], IdealGear) for g in range(1, 7))
    x0 = s15.initial_state("shift", SHIFT)
    assert not any(".backlash." in k for k in x0)
    m = s15.model(scenario="shift", shift=SHIFT, backlash=1.0)
    held = {g for g in range(1, 7) if isinstance(m.components[f"mesh{g}"], BacklashGear)}
    assert held == {3, 4}
    for g in (3, 4):
        mesh = m.components[f"mesh{g}"]
        assert mesh.value("c") == REC.c_mesh(g, TR) and mesh.value("d") == REC.d_mesh
        assert mesh.value("b") == pytest.approx(REC.b_mesh(g, TR))
        assert abs(mesh.value("phi_rel0")) == pytest.approx(REC.b_mesh(g, TR) / 2)
    # the synchronisers stay, without dog-tooth backlash unless dog_backlash is given
    assert type(m.components["sync1"]).__name__ == "EngagedSynchroniser"
    assert m.components["sync1"].value("b_teeth") == 0.0 and m.components["sync2"].value("b_teeth") == 0.0


def test_start_flanks_from_the_drag_and_inertia_by_hand():
    """The quasi-static mesh torques' signs by hand: gear 3 drives (engine torque); gear 4's input side, engaged
    and accelerating with the car, is pushed forward by its open clutch's drag (the drum turns faster than hub 2
    in 3rd), more than its inertia needs: drive flank too. In the 4-3 downshift the on-coming path 1 turns
    faster than the drum: its clutch drag brakes it, the coast flank."""
    assert s15.mesh_flanks("shift", "3-4") == {3: 1, 4: 1}
    assert s15.mesh_flanks("shift", "4-3") == {4: 1, 3: -1}
    T = s15.mesh_torques("shift", "3-4")
    op = s15.operating_point("3-4")
    # the driving mesh carries the engine torque at the gear, less the inertia torques of the engine side
    assert 0.9 * op["T_engine"] * GB.ratio(3) < T[3] < op["T_engine"] * GB.ratio(3)


def test_start_is_in_contact_and_at_rest():
    """Until the controller acts (t_shift - t_prep) both meshes stay on their start flank, without a contact
    event, and carry the torque of the model without backlash (rigid meshes) from the same start: within
    0.25 N m, the off-going path's drag that the quasi-static start lumps at the carrier (a few tenths of a N m;
    the engine map's drift along the rising speed, 2 N m over the window, is in both runs)."""
    res, plain = run(1.0), plain_from_backlash_start()
    t_quiet = SETTINGS.t_shift - SETTINGS.t_prep
    grid = np.linspace(0.0, t_quiet, 401)
    for g, e in ((3, MESH_A), (4, MESH_B)):
        ev = bl.contact_events(res, e)
        assert not ev.losses or min(ev.losses) > t_quiet, e
        assert np.all(bl.contact_state(res, e)[res.t < t_quiet] == 1), e
        a, b = on_grid(res, res[f"{e}.tau"], grid), on_grid(plain, plain[f"mesh{g}.flange_b.tau"], grid)
        assert np.max(np.abs(a - b)) < 0.25, (e, np.max(np.abs(a - b)))


# -- zero backlash ------------------------------------------------------------------------------------------------
NAMES = ("engine.w", "hub2.w", "clutch1.tau", "clutch2.tau", "half_shaft_l.tau", "vehicle.w")


def test_zero_backlash_follows_the_model_without_backlash():
    """With b = 0 the contacts are springs in series with the rigid meshes: the shuffle (lowest mode) runs
    slower by df (the two models linearised at the same point after lock-up); the difference of the two runs is
    bounded by the phase drift 2 pi df t of an oscillation of the plain run's peak-to-peak, plus the static
    deflection difference (1e-4 of the signal)."""
    plain, zero = plain_from_backlash_start(), run(0.0)
    assert zero.params["mesh3.b"] == 0.0 and zero.params["mesh4.b"] == 0.0
    for e in (MESH_A, MESH_B):
        assert not bl.contact_events(zero, e).losses
    t_p = zero.t[-1] - 0.05
    f_plain = lowest_mode(ac.compile_model(plain.model), plain.at(t_p))
    f_zero = lowest_mode(ac.compile_model(zero.model), zero.at(t_p))
    df = f_plain - f_zero
    assert 0 < df < 0.002 * f_plain
    grid = np.linspace(0.0, zero.t[-1], 3001)
    drift = 2 * math.pi * df * zero.t[-1]
    for n in NAMES:
        a, b = on_grid(plain, plain[n], grid), on_grid(zero, zero[n], grid)
        bound = 1.5 * drift * np.ptp(a) + 1e-4 * np.max(np.abs(a))
        assert np.max(np.abs(a - b)) <= bound, (n, np.max(np.abs(a - b)), bound)
    q0, qp = s15.metrics(zero, SHIFT), s15.metrics(plain, SHIFT)
    assert abs(q0.t_lockup - qp.t_lockup) < 2e-3


# -- contact loss and regain --------------------------------------------------------------------------------------
def test_offgoing_mesh_loses_contact_at_the_release_and_lands_on_the_coast_flank():
    res, plain = run(1.0), plain_from_backlash_start()
    tau = plain["mesh3.flange_b.tau"]                 # the plain model's off-going mesh, at the gear
    after = plain.t > SETTINGS.t_shift
    flip = np.flatnonzero((np.sign(tau[1:]) != np.sign(tau[:-1])) & after[1:])
    t_rev = plain.t[flip[0] + 1]
    events = set(res.t[1:][np.diff(res.t) == 0])      # instants held twice: located events
    ev = bl.contact_events(res, MESH_A)
    assert ev.losses and ev.regains
    assert min(ev.losses) > SETTINGS.t_shift
    assert abs(ev.losses[0] - t_rev) < 0.02, (ev.losses[0], t_rev)
    assert set(ev.losses) <= events and set(ev.regains) <= events
    t_land = bl.landing(res, MESH_A, SETTINGS.t_shift)
    assert t_land is not None and t_land > ev.losses[0]
    state = bl.contact_state(res, MESH_A)
    assert state[np.searchsorted(res.t, t_land, side="right") - 1] == -1
    # at the end the off-going path is dragged along by the output: the coast flank
    assert state[-1] == -1
    # the on-coming mesh takes over the drive on the flank its preload held
    sb = bl.contact_state(res, MESH_B)
    assert sb[0] == 1 and sb[-1] == 1
    assert bl.landing(res, MESH_B, 0.0) is None


def test_impact_torque_grows_with_the_backlash():
    peaks = {}
    for scale in (1.0, 2.0):
        res = run(scale)
        peaks[scale] = bl.impact_torque(res, MESH_A, SETTINGS.t_shift)
        assert peaks[scale] is not None
    assert peaks[2.0] > peaks[1.0] > 0


# -- energy balance, lock-up ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("backlash", [None, 0.0, 1.0, 2.0])
def test_energy_balance(backlash):
    res = run(backlash)
    eb = s15.energy_balance(res)
    assert eb["engine_work"] > 1e3
    if backlash is not None:
        assert "mesh3" in eb["parts"] and "mesh4" in eb["parts"]
        assert eb["parts"]["mesh3"] > 0 and eb["parts"]["mesh4"] > 0
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb


@pytest.mark.parametrize("backlash", [1.0, 2.0])
def test_each_contact_balances_its_own_energy(backlash):
    """The contacts' energy is millijoules (0.5 T^2 / c at 117 N m and 7e5 N m/rad: 10 mJ), far below the
    whole-run balance's tolerance (2e-5 of 25 kJ), so each contact is checked on its own: the work the flanges
    do on it, integral of tau w_rel, = the change of its contact energy c/2 (|D| - b/2)^2 (from its angle, the
    run's b, c, phi_rel0) + its loss (integral of loss_power), to 1e-3 of the integral of |tau w_rel|."""
    res = run(backlash)

    def integral(y):
        return float(np.sum(np.diff(res.t) * 0.5 * (y[1:] + y[:-1])))
    for g in (3, 4):
        e = f"mesh{g}.backlash"
        b, c, off = (res.params[f"mesh{g}.{p}"] for p in ("b", "c", "phi_rel0"))
        E = 0.5 * c * np.maximum(np.abs(res[f"{e}.phi_rel"] - off) - b / 2, 0.0) ** 2
        p = res[f"{e}.tau"] * res[f"{e}.w_rel"]
        loss = integral(res[f"{e}.loss_power"])
        assert loss > 0
        assert abs(integral(p) - (E[-1] - E[0]) - loss) < 1e-3 * integral(np.abs(p)), e


@pytest.mark.parametrize("backlash", [1.0, 2.0])
def test_lockup_speeds(backlash):
    res = run(backlash)
    q = s15.metrics(res, SHIFT)
    assert np.isfinite(q.t_lockup) and q.t_lockup < res.t[-1] - 0.05
    late = res.t > q.t_lockup + 0.05
    w_out = res["sync_hub2.w"][late]
    hub = res["hub2.w"][late]
    assert np.allclose(hub, res["clutch_drum.w"][late], rtol=0, atol=1e-9 * np.max(hub))
    assert np.max(np.abs(hub - GB.ratio(4) * w_out)) < 2e-3 * np.max(hub)
    assert np.max(np.abs(res["engine.w"][late] - GB.ratio(4) * w_out)) < 5e-3 * np.max(hub)
    assert np.max(np.abs(w_out - GB.final_drive * res["vehicle.w"][late])) < 5e-3 * np.max(w_out)
    assert res.modes["clutch1"][-1] == "free"
    # the off-going path (through its backlash mesh, in contact at the end) at the old ratio
    assert abs(res["pinions1.w"][-1] - GB.ratio(3) * res["sync_hub1.w"][-1]) < 2e-3 * hub[-1]


def test_combined_with_backlash():
    """Combined pre-selection and shift: the free gear 4, held on its mesh only by its drag, loses and regains
    contact while its synchroniser engages; the off-going mesh as in the shift; the energy balance closes."""
    res = run(1.0, "combined")
    ev = s15.sync_events(res, 2)
    eb4 = bl.contact_events(res, MESH_B)
    assert eb4.losses and min(eb4.losses) > ev["synchronising"] - 1e-3
    assert bl.contact_events(res, MESH_A).losses
    eb = s15.energy_balance(res)
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb


# -- errors -------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [-1.0, "1", True, math.nan, 11.0])
def test_bad_backlash_is_a_typed_error(bad):
    with pytest.raises(ParameterError, match="backlash"):
        s15.model(scenario="shift", backlash=bad)
    with pytest.raises(ParameterError, match="backlash"):
        s15.initial_state("shift", backlash=bad)
    with pytest.raises(ParameterError, match="dog_backlash"):
        s15.model(scenario="shift", dog_backlash=bad)
    with pytest.raises(ParameterError, match="dog_backlash"):
        s15.backlash_params(None, dog=bad)


def test_model_error_is_not_raised_for_valid_scales():
    for scale in (0.0, 0.5, 3):
        assert not isinstance(s15.model(scenario="shift", backlash=scale), ModelError)


# -- report ---------------------------------------------------------------------------------------------------------
def test_report_section_lists_the_contacts_and_the_metrics():
    res_b, res_0 = run(1.0), plain_from_backlash_start()
    summary = s15.contact_summary(res_b, SHIFT)
    assert set(summary) == {MESH_A, MESH_B}
    ev = bl.contact_events(res_b, MESH_A, SETTINGS.t_shift - SETTINGS.t_prep)
    assert summary[MESH_A]["losses"] == len(ev.losses) > 0 and summary[MESH_A]["flank"] == -1
    assert summary[MESH_A]["impact"] == bl.impact_torque(res_b, MESH_A, SETTINGS.t_shift - SETTINGS.t_prep)
    assert summary[MESH_B]["losses"] == 0 and summary[MESH_B]["final_flank"] == 1
    text = "\n".join(s15._backlash_section(res_b, res_0, SHIFT, SETTINGS, 1.0))
    assert "| mesh3.backlash | " in text and "| mesh4.backlash | 0 | 0 |" in text
    assert "| shift time | s |" in text and "Energy balance of the backlash run" in text
    assert "| sync1 |" not in text and "dog teeth without backlash" in text


def test_report_section_lists_the_dog_teeth():
    res_b, res_0 = dog_run(), plain_from_backlash_start()
    summary = s15.contact_summary(res_b, SHIFT)
    assert set(summary) == {MESH_A, MESH_B, "sync1", "sync2"}
    ev = s15.dog_contact_events(res_b, 1, T_QUIET)
    assert summary["sync1"]["losses"] == len(ev["losses"]) > 0 and summary["sync1"]["flank"] == -1
    assert summary["sync1"]["impact"] == ev["impact"] > 0
    assert summary["sync2"]["losses"] == 0 and summary["sync2"]["final_flank"] == 1
    text = "\n".join(s15._backlash_section(res_b, res_0, SHIFT, SETTINGS, 1.0, DOG))
    assert "## Backlash (mesh 1, dog teeth 1 x the record's nominal)" in text
    assert "| sync1 | " in text and "| sync2 | 0 | 0 |" in text and "| mesh3.backlash | " in text


def test_cli_rejects_bad_backlash_options():
    for argv in (["--backlash", "-1"], ["--scenario", "preselect", "--backlash", "1"], ["--dog-backlash", "-1"],
                 ["--scenario", "preselect", "--dog-backlash", "1"]):
        with pytest.raises(SystemExit):
            s15.main(argv)


# -- dog-tooth backlash -------------------------------------------------------------------------------------------
DOG = 1.0
T_QUIET = SETTINGS.t_shift - SETTINGS.t_prep


def dog_run():
    """The 3-4 shift with nominal mesh and dog-tooth backlash (the compiled model of run(1.0))."""
    return run(1.0, dog=DOG)


def located(res):
    """Instants held twice in a result: located events."""
    return set(res.t[1:][np.diff(res.t) == 0])


def first_sign_change(res, name, t_from):
    y = res[name]
    after = res.t > t_from
    flip = np.flatnonzero((np.sign(y[1:]) != np.sign(y[:-1])) & after[1:])
    return res.t[flip[0] + 1]


def test_dog_option_sets_the_teeth_backlash_on_their_start_flanks():
    """b_teeth = scale x rec.b_dog on both synchronisers, the engaged ones' gap put beside their start
    deflection (phi_teeth0 = -flank b/2); the flanks by hand: each path's teeth carry its mesh torque less the
    gear's inertia torque J_gear a_out, the same on both paths (both gears on output shafts), so their signs
    are the meshes' (3-4: both drive; 4-3: the on-coming path 1 braked by its clutch drag, coast); the run-time
    parameters equal the model's; the start (x0) does not depend on the dog backlash."""
    b = DOG * REC.b_dog
    assert b == pytest.approx(2e-4 / 0.028)
    for shift, flanks in (("3-4", {1: 1, 2: 1}), ("4-3", {2: 1, 1: -1})):
        assert s15.dog_flanks("shift", shift) == flanks
        Tm, Tt = s15.mesh_torques("shift", shift), s15.teeth_torques("shift", shift)
        a, bb = (int(x) for x in shift.split("-"))
        ka, kb = (1 if a % 2 else 2), (1 if bb % 2 else 2)
        inertia = Tm[a] - Tt[ka]
        assert 0 < inertia < 0.05 and Tm[bb] - Tt[kb] == pytest.approx(inertia, abs=1e-9)
    m = s15.model(scenario="shift", shift=SHIFT, backlash=1.0, dog_backlash=DOG)
    p = s15.backlash_params(1.0, "shift", SHIFT, dog=DOG)
    for k in (1, 2):
        sy = m.components[f"sync{k}"]
        assert sy.value("b_teeth") == pytest.approx(b) and sy.value("phi_teeth0") == pytest.approx(-b / 2)
        assert p[f"sync{k}.b_teeth"] == sy.value("b_teeth") and p[f"sync{k}.phi_teeth0"] == sy.value("phi_teeth0")
    assert s15.initial_state("shift", SHIFT, backlash=1.0, dog_backlash=DOG) == s15.initial_state(
        "shift", SHIFT, backlash=1.0)
    # the pre-selecting synchroniser of 'combined' meshes at the gap centre: no offset parameter
    mc = s15.model(scenario="combined", shift=SHIFT, sync_actuation="force", dog_backlash=DOG)
    assert mc.components["sync2"].value("b_teeth") == pytest.approx(b)
    assert "phi_teeth0" not in mc.components["sync2"].declarations(ac.Parameter)
    assert mc.components["sync1"].value("phi_teeth0") == pytest.approx(-b / 2)


def test_dog_start_is_steady_and_runs_like_the_mesh_model_until_the_release():
    """The teeth start at rest relative (w_rel = 0, a_rel = 0: the quasi-static start) in contact on their
    flanks, stay there without a contact change until the controller acts, and until the first teeth contact
    loss the run is the mesh-only run (in contact the elasto-backlash law is the spring-damper shifted by b/2)."""
    res, ref = dog_run(), run(1.0)
    for k in (1, 2):
        assert res[f"sync{k}.w_rel"][0] == 0.0
        # a 1 N m imbalance on gear 3 or 4 (J_gear ~ 1e-3 kg m^2) would be ~1e3 rad/s^2
        assert abs(res[f"sync{k}.a_rel"][0]) < 1e-6
        st = s15.dog_contact_state(res, k)
        assert st[0] == 1 and np.all(st[res.t < T_QUIET] == 1), k
        ev = s15.dog_contact_events(res, k)
        assert not ev["losses"] or min(ev["losses"]) > T_QUIET
    # the law differs from the spring-damper once the damping torque reaches the spring torque (the limit of the
    # no-pulling law), just before a contact opens: compare up to the first such instant of either synchroniser
    t_first = min(s15.dog_contact_events(res, 1)["losses"])
    for k in (1, 2):
        lim = np.abs(res.params[f"sync{k}.d_teeth"] * res[f"sync{k}.w_rel"]) >= np.abs(
            res.params[f"sync{k}.c_teeth"] * res[f"sync{k}.teeth_deflection"])
        if lim.any():
            t_first = min(t_first, res.t[np.argmax(lim)])
    assert t_first > SETTINGS.t_shift
    grid = np.linspace(0.0, t_first, 801)
    for n in ("sync1.tau_teeth", "sync2.tau_teeth", "engine.w", "half_shaft_l.tau"):
        a, b = on_grid(res, res[n], grid), on_grid(ref, ref[n], grid)
        # two integrations at rtol 1e-6 whose steps differ after the controller's events (an offset of the gap
        # by b/2 wrongly placed would show as c_teeth b/2 = 714 N m)
        assert np.max(np.abs(a - b)) < 1e-4 * np.max(np.abs(b)), (n, np.max(np.abs(a - b)))


def test_offgoing_dog_teeth_leave_contact_when_unloaded_the_oncoming_carry_the_drive():
    res, ref = dog_run(), run(1.0)
    t_rev = first_sign_change(ref, "sync1.tau_teeth", SETTINGS.t_shift)
    ev = s15.dog_contact_events(res, 1, SETTINGS.t_shift)
    assert ev["losses"] and ev["regains"]
    assert abs(ev["losses"][0] - t_rev) < 0.02, (ev["losses"][0], t_rev)
    ev_all = s15.dog_contact_events(res, 1)
    assert set(ev_all["losses"]) <= located(res) and set(ev_all["regains"]) <= located(res)
    # the unloaded off-going path is dragged by the output after the upshift: coast flank, as its mesh
    assert ev["landing_flank"] == -1 and s15.dog_contact_state(res, 1)[-1] == -1
    assert bl.contact_state(res, MESH_A)[-1] == -1
    # the on-coming teeth, preloaded on the drive flank by clutch 2's drag, carry the drive after lock-up on it
    q = s15.metrics(res, SHIFT)
    late = res.t > q.t_lockup + 0.05
    assert np.all(s15.dog_contact_state(res, 2)[late] == 1)
    assert np.mean(res["sync2.tau_teeth"][late]) == pytest.approx(np.mean(ref["sync2.tau_teeth"][ref.t > q.t_lockup
                                                                                                 + 0.05]), rel=0.01)
    assert np.mean(res["sync2.tau_teeth"][late]) > 50
    # every instant in contact pushes (gear leads on the drive flank)
    for k in (1, 2):
        st = s15.dog_contact_state(res, k)
        assert np.all(res[f"sync{k}.tau_teeth"][st == 1] >= -1e-9) and np.all(res[f"sync{k}.tau_teeth"][st == -1]
                                                                             <= 1e-9)
        assert np.all(np.abs(res[f"sync{k}.tau_teeth"][st == 0]) < 1e-9)


def _teeth_energy_check(res, k):
    """work of the flanges on the teeth, integral tau_teeth w_rel = change of c/2 teeth_deflection^2 + the
    teeth's loss (the synchroniser's loss power: the sleeve is at rest, the cone unloaded) in the engaged
    phase, to 1e-3 of the integral of |tau_teeth w_rel|; the stored energy from the angle by hand,
    c/2 (|D| - b/2)^2."""
    eng = np.asarray(res.modes[f"sync{k}"]) == "engaged"
    i0 = np.flatnonzero(eng)[0]
    t, sl = res.t[i0:], slice(i0, None)
    assert np.all(eng[sl])

    def integral(y):
        return float(np.sum(np.diff(t) * 0.5 * (y[1:] + y[:-1])))
    b, off = res.params[f"sync{k}.b_teeth"], res.params.get(f"sync{k}.phi_teeth0", 0.0)
    D = res[f"sync{k}.phi_rel"][sl] - res[f"sync{k}.phi_lock"][sl] - off
    E = 0.5 * res.params[f"sync{k}.c_teeth"] * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
    p = res[f"sync{k}.tau_teeth"][sl] * res[f"sync{k}.w_rel"][sl]
    loss = integral(res[f"sync{k}.loss_power"][sl])
    assert loss > 0
    assert abs(integral(p) - (E[-1] - E[0]) - loss) < 1e-3 * integral(np.abs(p)), k
    return loss


def test_dog_energy_balance():
    res = dog_run()
    eb = s15.energy_balance(res)
    assert eb["engine_work"] > 1e3
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb
    for k in (1, 2):
        _teeth_energy_check(res, k)


def test_zero_dog_backlash_is_the_model_without():
    """Scale 0: b_teeth = 0 (the spring-damper teeth), no offset, the same start and the same run."""
    m0 = s15.model(scenario="shift", shift=SHIFT, backlash=1.0, dog_backlash=0.0)
    m = s15.model(scenario="shift", shift=SHIFT, backlash=1.0)
    for k in (1, 2):
        assert m.components[f"sync{k}"].value("b_teeth") == 0.0 == m0.components[f"sync{k}"].value("b_teeth")
        assert m.components[f"sync{k}"].value("phi_teeth0") == 0.0 == m0.components[f"sync{k}"].value("phi_teeth0")
        for n in ("c_teeth", "d_teeth"):
            assert m0.components[f"sync{k}"].value(n) == m.components[f"sync{k}"].value(n)
    t_end = 0.05
    zero, ref = run(1.0, dog=0.0, t_end=t_end), run(1.0)
    keep = ref.t <= t_end
    for n in ("sync1.tau_teeth", "sync2.tau_teeth", "engine.w", "vehicle.w"):
        assert np.allclose(on_grid(zero, zero[n], ref.t[keep]), ref[n][keep], rtol=1e-9, atol=1e-9), n


# -- the 4-3 downshift with backlash -----------------------------------------------------------------------------
T_END_43 = SETTINGS.t_shift + SETTINGS.inertia_phase + SETTINGS.torque_phase + 0.1   # test_dct_shift_15dof's


def _check_downshift(res, *, meshes):
    """The combined 4-3 with dog backlash (and mesh backlash if `meshes`): pre-selection of gear 3 engaged before
    the hand-over, its teeth meshing at the gap centre and taking up the backlash onto the drive flank after
    the hand-over; lock-up at output speed x ratio 3; the energy balance."""
    ev = s15.sync_events(res, 1)
    assert ev["engaged"] < T_QUIET                            # engaged before the controller acts
    st1 = s15.dog_contact_state(res, 1)
    i_mesh = np.searchsorted(res.t, ev["meshing"], side="right")
    assert st1[i_mesh] == 0                                   # meshed at the gap centre
    # before the hand-over the engaged idle path turns faster than the drum, braked by clutch 1's drag: the
    # coast flank (as the 'shift' start, dog_flanks); at the hand-over the teeth take up the backlash: the
    # first landing after t_shift is on the drive flank, before lock-up
    assert st1[np.searchsorted(res.t, SETTINGS.t_shift)] == -1 == s15.dog_flanks("shift", "4-3")[1]
    ev_on = s15.dog_contact_events(res, 1, SETTINGS.t_shift)
    assert ev_on["landing_flank"] == 1 and ev_on["impact"] > 0
    eb = s15.energy_balance(res)
    assert abs(eb["residual"]) < 2e-5 * eb["engine_work"], eb
    q = s15.metrics(res, "4-3")
    assert np.isfinite(q.t_lockup) and q.t_lockup < res.t[-1] - 0.05
    assert ev_on["landing"] < q.t_lockup
    late = res.t > q.t_lockup + 0.05
    w_out, hub = res["sync_hub1.w"][late], res["hub1.w"][late]
    assert np.allclose(hub, res["clutch_drum.w"][late], rtol=0, atol=1e-9 * np.max(hub))
    assert np.max(np.abs(hub - GB.ratio(3) * w_out)) < 2e-3 * np.max(hub)
    assert np.max(np.abs(res["engine.w"][late] - GB.ratio(3) * w_out)) < 5e-3 * np.max(hub)
    # after lock-up the on-coming teeth drive (power-on downshift), in contact on the drive flank
    assert np.all(st1[late] == 1) and np.min(res["sync1.tau_teeth"][late]) > 0
    # the off-going path (gear 4) is no longer loaded: its teeth leave their drive flank at the hand-over
    assert s15.dog_contact_events(res, 2, SETTINGS.t_shift)["losses"]
    for k in (1, 2):
        _teeth_energy_check(res, k)
    if meshes:
        assert bl.contact_events(res, "mesh4.backlash", SETTINGS.t_shift).losses
        assert bl.contact_state(res, "mesh3.backlash")[late][-1] == 1
    return q


def test_downshift_43_with_dog_backlash():
    """Dog backlash only, the meshes rigid (the compiled model of test_dct_shift_15dof's combined 4-3), up to
    0.1 s after the torque phase."""
    _check_downshift(run(None, "combined", dog=DOG, shift="4-3", t_end=T_END_43), meshes=False)


def test_downshift_43_with_mesh_and_dog_backlash():
    """Mesh and dog backlash, the full run: the checks of the dog-only run, the off-going mesh's loss at the
    hand-over, the on-coming mesh on its drive flank at the end, the report's contact summary."""
    res = run(1.0, "combined", dog=DOG, shift="4-3")
    _check_downshift(res, meshes=True)
    summary = s15.contact_summary(res, "4-3")
    assert set(summary) == {"sync1", "sync2", "mesh4.backlash", "mesh3.backlash"}
    assert summary["sync1"]["final_flank"] == 1
