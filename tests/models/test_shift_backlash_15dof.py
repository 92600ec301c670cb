"""15-DOF shift with mesh backlash (acausal.models.dct_shift_15dof, `model(backlash=...)`, Walker thesis ch. 11)
against independent checks.

Runs: the 3-4 power-on upshift ('shift': both gears engaged, the chapter 9 controller hands clutch 1 over to
clutch 2) without backlash and with the meshes of gears 3 and 4 as BacklashGear contacts at 0, 1 and 2 x the
record's backlash (one compiled model: b and phi_rel0 are runtime parameters); the combined pre-selection and
shift with backlash is slow-marked.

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
errors.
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


def run(backlash, scenario="shift"):
    """The runs of this module, simulated once (the backlash sizes share one compiled model)."""
    key = (scenario, backlash)
    if key not in _RUNS:
        _RUNS[key] = s15.simulate(scenario, SHIFT, sync_actuation="force", backlash=backlash)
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
    # the synchronisers stay (dog-tooth backlash is not modelled in the shift)
    assert type(m.components["sync1"]).__name__ == "EngagedSynchroniser"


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


@pytest.mark.slow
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


def test_cli_rejects_bad_backlash_options():
    for argv in (["--backlash", "-1"], ["--scenario", "preselect", "--backlash", "1"]):
        with pytest.raises(SystemExit):
            s15.main(argv)
