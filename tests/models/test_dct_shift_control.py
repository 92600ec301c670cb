"""Controlled clutch-to-clutch shifts (acausal.models.dct_shift_control) against independent checks.

Checks: no tie-up (the off-going clutch never carries torque against the drive direction beyond 2 % of its
pre-shift torque, and is open by the time the on-coming clutch carries the engine torque); lock-up speed =
output-shaft speed x the new gear ratio; the energy balance of every run (engine work = kinetic and potential
energy change + dissipation), computed here from the signals; a rigid reduced driveline against the closed
form J_e dw / (T_clutch - T_engine); the clutch torque each shift uses against the hydraulics' capacity; the
pressure loop against a VFS characteristic error. The open-loop reference run shows that the checks can fail.
Drag (the default): every drag element opposes its slip and dissipates, the open clutch's drag vanishes while
it is stuck, the energy balance counts the drag, the pre-shift acceleration equals the hand balance with the
simulated drag power, and colder oil (a run-time parameter) dissipates more.
"""

import math

import numpy as np
import pytest

import acausal as ac
from acausal.library.rotational import Inertia, Speed, Torque
from acausal.models import dct_shift_control as sc
from acausal.models.dct_powertrain_4dof import add_gearbox, reduced_4dof
from acausal.models.params.transmission import TRANSMISSION as TR

_RUNS = {}


def run(shift, controller="torque", drag=True, **settings):
    key = (shift, controller, drag, tuple(sorted(settings.items())))
    if key not in _RUNS:
        _RUNS[key] = sc.simulate(shift, controller, settings=sc.ShiftSettings(**settings), drag=drag)
    return _RUNS[key]


def clutches(shift):
    a, b = (int(x) for x in shift.split("-"))
    return f"clutch{1 if a % 2 else 2}", f"clutch{1 if b % 2 else 2}", a, b


def integral(t, y):
    return float(np.sum(np.diff(t) * 0.5 * (y[1:] + y[:-1])))


def energy_residual(res, shift):
    """Engine work - (stored energy change) - dissipated energy, with the inertias and springs of the record."""
    a, b = (int(x) for x in shift.split("-"))
    odd, even = (a, b) if a % 2 else (b, a)
    p = reduced_4dof(TR, gear_odd=odd, gear_even=even)
    gb, v = TR.gearbox, TR.vehicle
    c_shaft = 1 / (1 / (2 * gb.c_half_shaft) + 1 / (2 * v.c_tyre_sidewall))
    J = {"engine": TR.engine.J + TR.dmf.J_primary, "clutch_drum": TR.dmf.J_secondary + TR.clutches.J_drum,
         "hub1": p.J_hub1, "hub2": p.J_hub2, "output": p.J_output, "wheels": 2 * (v.J_wheel_hub + v.J_tyre)}
    kin = sum(0.5 * j * res[f"{n}.w"] ** 2 for n, j in J.items()) + 0.5 * v.mass * res["vehicle.v"] ** 2
    pot = (0.5 * TR.dmf.c * res["dmf.phi_rel"] ** 2 + 0.5 * c_shaft * res["driveline.phi_rel"] ** 2
           + 0.5 * 2 * v.c_tyre * res["vehicle.phi_tyre"] ** 2
           + v.mass * v.g * math.sin(v.grade) * res["vehicle.x"])
    work = integral(res.t, res["engine_source.tau"] * res["engine.w"])
    loss = sum(res[f"{n}.loss_power"] for n in ("clutch1", "clutch2", "dmf", "driveline", "vehicle"))
    loss = loss + sum(res[n] for n in drag_losses(res))             # every drag element of the run
    stored = (kin[-1] + pot[-1]) - (kin[0] + pot[0])
    return work, stored, integral(res.t, loss)


def drag_losses(res):
    """The loss_power signals of the run's drag elements (named drag_<element>)."""
    return [n for n in res.names if n.startswith("drag_") and n.endswith(".loss_power")]


# -- the 3-4 power-on upshift ----------------------------------------------------------------------------------------
def tie_up_bound(res, off, on, T_pre):
    """Largest reversed off-going torque the controller allows: 2 % of its pre-shift torque without drag. With drag
    the controller (which does not know the drag) hands the engine torque to the on-coming clutch while the drum
    also loses the on-coming clutch's open drag T_d: the off-going torque crosses zero while its capacity is still
    margin x T_d, and it releases carrying that much reversed torque (the drag read from the run at release)."""
    t_free = [e.t for e in res.events.for_component(off) if e.to_mode == "free"][0]
    name = f"drag_{on}_drag.tau"
    T_d = abs(float(np.interp(t_free, res.t, res[name]))) if name in res else 0.0
    return 0.02 * T_pre + sc.ShiftSettings().margin * T_d * 1.05     # 5 %: the drum's inertia torque


def test_controlled_upshift_has_no_tie_up_and_releases_in_time():
    res = run("3-4")
    off, on, _, _ = clutches("3-4")
    pre = (res.t > 0.1) & (res.t < 0.2)
    T_pre = -np.mean(res[f"{off}.tau"][pre])                     # drive direction: clutch tau < 0
    assert T_pre > 50.0
    assert np.max(res[f"{off}.tau"]) <= tie_up_bound(res, off, on, T_pre)   # never against the drive beyond that
    plain = run("3-4", drag=False)                                # without drag: 2 % of the pre-shift torque
    pre0 = (plain.t > 0.1) & (plain.t < 0.2)
    assert np.max(plain[f"{off}.tau"]) <= 0.02 * -np.mean(plain[f"{off}.tau"][pre0])
    t_free = [e.t for e in res.events.for_component(off) if e.to_mode == "free"][0]
    carries = res.t[np.abs(res[f"{on}.tau"]) >= 0.98 * res["engine_source.tau_mean"]]
    assert t_free <= carries[0] + 1e-3                           # open when the on-coming carries the engine torque
    # the open-loop capacity crossover ties up: the off-going clutch carries reversed torque
    ref = run("3-4", "open_loop")
    assert np.max(ref[f"{off}.tau"]) > 0.5 * T_pre


def test_upshift_locks_at_the_new_synchronous_speed():
    res = run("3-4")
    off, on, a, b = clutches("3-4")
    locks = [e for e in res.events.for_component(on) if e.to_mode == "stuck"]
    assert len(locks) == 1 and res.modes[on][-1] == "stuck"
    after = res.t >= locks[0].t
    ratio = TR.gearbox.ratio(b)
    assert np.allclose(res["clutch_drum.w"][after], ratio * res["output.w"][after], rtol=1e-9)
    assert res.final("engine.w") == pytest.approx(ratio * res.final("output.w"), rel=2e-3)   # DMF twist moves
    # lock-up where the controller put it: end of the inertia phase, within the reference's approach
    s = sc.ShiftSettings()
    assert abs(locks[0].t - (s.t_shift + s.torque_phase + s.inertia_phase)) < 0.03


@pytest.mark.parametrize("controller", ["torque", "open_loop"])
def test_energy_balance_of_the_upshift(controller):
    res = run("3-4", controller)
    work, stored, lost = energy_residual(res, "3-4")
    assert work > 1e4
    assert abs(work - stored - lost) < 1e-4 * work, (work, stored, lost)
    assert np.min(res["clutch1.loss_power"]) > -1e-6 and np.min(res["clutch2.loss_power"]) > -1e-6
    drag = integral(res.t, sum(res[n] for n in drag_losses(res)))
    assert 0.005 * work < drag < 0.1 * work                          # drag is in the balance and not negligible
    eb = sc.energy_balance(res, "3-4")
    assert eb["drag"] == pytest.approx(drag, rel=1e-12) and abs(eb["residual"]) < 1e-4 * work


# -- drag in the shift ------------------------------------------------------------------------------------------------
def test_drag_opposes_slip_and_the_stuck_clutch_has_none():
    res = run("3-4")
    names = [n.removesuffix(".loss_power") for n in drag_losses(res)]
    assert len(names) == len(sc.drag_names("3-4")) == 27               # 29 elements less the held gears' needles
    for n in names:
        w, tau = res[f"{n}.w_rel"], res[f"{n}.tau"]
        assert np.min(res[f"{n}.loss_power"]) >= -1e-9, n
        moving = np.abs(w) > 1e-3
        assert np.all(np.sign(tau[moving]) == np.sign(w[moving])), n
    for k in (1, 2):
        stuck = res.modes[f"clutch{k}"] == "stuck"
        assert stuck.any() and np.max(np.abs(res[f"drag_clutch{k}_drag.tau"][stuck])) < 1e-6
    # the open on-coming clutch drags before the shift: the drum (engine speed) pulls the slower hub 2 forwards
    pre = res.t < 0.2
    assert np.all(res["drag_clutch2_drag.w_rel"][pre] < 0) and np.all(res["drag_clutch2_drag.tau"][pre] < -0.1)


def test_pre_shift_acceleration_includes_the_drag():
    """Before the shift the powertrain accelerates rigidly in 3rd: J_tot * alpha = T_e i - T_road - P_drag / w_wheel,
    with P_drag the drag elements' simulated loss power; against the run without drag, the acceleration falls by
    P_drag / (w_wheel J_tot) (the engine torque map and road load the same at the same speed)."""
    v = TR.vehicle
    p = reduced_4dof(TR, gear_odd=3, gear_even=4)
    i_tot = p.overall_ratio(1)
    J_tot = ((p.J_engine + p.J_drum) * i_tot ** 2 + p.J_gearbox + 2 * (v.J_wheel_hub + v.J_tyre) + v.J)
    with_drag, without = run("3-4"), run("3-4", drag=False)
    k = np.searchsorted(with_drag.t, 0.05)
    k0 = np.searchsorted(without.t, 0.05)
    w_wheel = with_drag["wheels.w"][k]
    P = sum(with_drag[n][k] for n in drag_losses(with_drag))
    assert P > 100.0
    dalpha = (without["vehicle.a"][k0] - with_drag["vehicle.a"][k]) / v.tyre_radius
    assert dalpha == pytest.approx(P / w_wheel / J_tot, rel=0.03)
    # and the start is quasi-static with the drag (no transient from the initial state)
    pre = with_drag.t < 0.2
    assert np.ptp(with_drag["vehicle.a"][pre]) < 0.1 * P / w_wheel / J_tot * v.tyre_radius + 5e-3


def test_colder_oil_more_drag_loss():
    warm = run("3-4")
    cold = sc.simulate("3-4", T_oil=313.15)
    assert cold.params["drag_clutch2_drag.T_oil"] == 313.15
    loss = {k: integral(r.t, sum(r[n] for n in drag_losses(r))) for k, r in (("warm", warm), ("cold", cold))}
    assert loss["cold"] > 1.3 * loss["warm"]
    work, stored, lost = energy_residual(cold, "3-4")
    assert abs(work - stored - lost) < 1e-4 * work


def test_controlled_shift_is_smoother_than_open_loop():
    q = sc.metrics(run("3-4"), "3-4")
    r = sc.metrics(run("3-4", "open_loop"), "3-4")
    assert q.peak_jerk < 0.3 * r.peak_jerk
    assert q.vdv < 0.6 * r.vdv
    assert q.overshoot < 0.05 * r.overshoot
    assert q.shuffle_amplitude < 0.3 * r.shuffle_amplitude
    assert q.clutch_energy["clutch1"] < 1.0 < r.clutch_energy["clutch1"]       # no energy in the off-going clutch
    # the engine torque cut lets the output torque sit at the new gear's level during the inertia phase:
    # engine torque x 4th-gear overall ratio, within 10 %
    t1 = sc.ShiftSettings().t_shift + sc.ShiftSettings().torque_phase
    res = run("3-4")
    mid = (res.t > t1 + 0.1) & (res.t < t1 + 0.2)
    level = np.mean(res["engine_source.tau_mean"][mid]) * TR.overall_ratio(4)
    assert np.mean(-res["driveline.tau"][mid]) == pytest.approx(level, rel=0.1)


def test_the_hydraulics_deliver_the_clutch_torque_the_shift_uses():
    """The largest normal force stays at or below the record's fn_max (line pressure), and the largest clutch
    torque of the shift below the capacity mu_s cgeo fn_max the record gives."""
    res = run("3-4")
    for label, k in (("off", 1), ("on", 2)):
        assert np.max(res[f"hydraulics_{label}.f_n"]) <= TR.clutch_fn_max(k) * (1 + 1e-9)
        assert np.max(np.abs(res[f"clutch{k}.tau"])) < TR.clutch_capacity(k)
    # the on-coming clutch reaches full force after the shift (line pressure)
    assert res.final("hydraulics_on.f_n") == pytest.approx(TR.clutch_fn_max(2), rel=1e-6)


def test_pressure_loop_corrects_a_vfs_characteristic_error():
    """With the plant's magnet force 10 % low, the feed-forward alone would give about 10 % less pressure; the
    PI loop on the pressure brings the on-coming pressure to the reference during the inertia phase."""
    res = run("3-4", vfs_gain_error=-0.1)
    s = sc.ShiftSettings()
    t = s.t_shift + s.torque_phase + 0.2
    i = np.searchsorted(res.t, t)
    p_ref, p = res["ref_limit_on.y"][i], res["hydraulics_on.p"][i]
    assert p == pytest.approx(p_ref, rel=0.01)
    res0 = run("3-4", vfs_gain_error=-0.1, k_pressure=1e-9, Ti_pressure=1e9)
    assert abs(res0["hydraulics_on.p"][np.searchsorted(res0.t, t)] / p_ref - 1) > 0.05


# -- a rigid reduced driveline: the closed form of the inertia phase ---------------------------------------------
def test_rigid_inertia_phase_duration_closed_form():
    """Engine + drum rigid (J_e), the gearbox held at a constant output speed, the off-going clutch open, the
    on-coming clutch at a constant normal force with constant mu: the engine decelerates from the 3rd-gear to
    the 4th-gear speed in J_e (w_3 - w_4) / (T_clutch - T_engine) and locks there."""
    p = reduced_4dof(TR, gear_odd=3, gear_even=4)
    mu, fn, T_e = 0.3, 1200.0, 80.0
    T_c = mu * TR.clutches.cgeo * fn
    w_out = 60.0
    m = ac.Model("rigid_inertia_phase")
    src = m.add(Torque("engine_torque", tau=T_e))
    eng = m.add(Inertia("engine", J=p.J_engine))
    tr = TR.__class__(clutches=TR.clutches.__class__(mu_table=((0.0, mu),), mu_static=mu))
    drum, spring = add_gearbox(m, p, tr, clutch_inputs={1: 0.0, 2: fn / tr.clutch_fn_max(2)})
    hold = m.add(Speed("hold", exact=True, w_ref=w_out))
    m.connect(src.flange, eng.flange_a)
    m.connect(eng.flange_b, drum.flange_a)
    m.connect(m.components["output"].flange_b, hold.flange)
    w3, w4 = p.ratio1 * w_out, p.ratio2 * w_out
    res = ac.simulate(ac.compile_model(m), 1.0, x0={"engine.w": w3}, rtol=1e-10, atol=1e-10, max_step=0.01)
    J_e = p.J_engine + p.J_drum
    t_lock = [e.t for e in res.events.for_component("clutch2") if e.to_mode == "stuck"][0]
    assert t_lock == pytest.approx(J_e * (w3 - w4) / (T_c - T_e), rel=1e-6)
    assert res.final("engine.w") == pytest.approx(w4, rel=1e-9)


def test_bad_shift_names():
    with pytest.raises(ac.ModelError, match="neighbouring"):
        sc.model(shift="3-5")
    with pytest.raises(ac.ModelError, match="from-to"):
        sc.model(shift="third")
    with pytest.raises(ac.ModelError, match="controller"):
        sc.model(controller="fuzzy")
    with pytest.raises(ac.ModelError, match="drag = 'yes'"):
        sc.model(drag="yes")
    with pytest.raises(ac.ParameterError, match="T_oil"):
        sc.drag_params("3-4", -5.0)


# -- other shifts (one compile per gear pair and direction) ------------------------------------------------------
@pytest.mark.parametrize("shift", ["1-2", "2-3", "4-5", "3-2"])
def test_every_controlled_shift(shift):
    """No tie-up, lock-up at the new ratio and the energy balance of the shifts without tests of their own (the
    3-4 upshift has the tests above, the 4-3 downshift test_power_on_downshift_4_3: these checks and its phases)."""
    res = run(shift)
    off, on, a, b = clutches(shift)
    pre = (res.t > 0.1) & (res.t < 0.2)
    T_pre = -np.mean(res[f"{off}.tau"][pre])
    assert np.max(res[f"{off}.tau"]) <= tie_up_bound(res, off, on, T_pre)
    assert res.modes[on][-1] == "stuck" and res.modes[off][-1] == "free"
    assert res.final("clutch_drum.w") == pytest.approx(TR.gearbox.ratio(b) * res.final("output.w"), rel=1e-9)
    work, stored, lost = energy_residual(res, shift)
    assert abs(work - stored - lost) < 1e-4 * work


def test_power_on_downshift_4_3():
    """The downshift runs its inertia phase first: the engine speeds up to the 3rd-gear speed, the on-coming
    clutch locks there, and the off-going clutch is released while it still drives (no tie-up)."""
    res = run("4-3")
    off, on, a, b = clutches("4-3")
    pre = (res.t > 0.1) & (res.t < 0.2)
    T_pre = -np.mean(res[f"{off}.tau"][pre])
    assert np.max(res[f"{off}.tau"]) <= tie_up_bound(res, off, on, T_pre)
    assert res.modes[on][-1] == "stuck" and res.modes[off][-1] == "free"
    assert res.final("clutch_drum.w") == pytest.approx(TR.gearbox.ratio(3) * res.final("output.w"), rel=1e-9)
    work, stored, lost = energy_residual(res, "4-3")
    assert abs(work - stored - lost) < 1e-4 * work
    q = sc.metrics(res, "4-3")
    assert 0.1 < q.inertia_phase < 0.5 and q.torque_phase > 0.0
