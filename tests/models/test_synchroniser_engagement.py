"""acausal.models.synchroniser_engagement (thesis chapter 4), the synchroniser option of
acausal.models.synchroniser_actuation, and quick runs of acausal.models.synchroniser_studies.

Checked against: the closed-form synchronisation time with the force ramp and the detent (D7 generalised,
integrated by hand below), the energy balance of a whole engagement, every up- and downshift of the
placeholder DCT engaging, the runtime parameters (one compilation for all gears), the CLI, and the studies'
physics (time ~ 1/force, energy ~ slip**2, the simulated block/clash against the closed-form boundary).
"""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import brentq

import acausal as ac
from acausal.cli import EXIT_OK, main
from acausal.errors import ParameterError
from acausal.models import synchroniser_actuation as actuation
from acausal.models import synchroniser_engagement as se
from acausal.models import synchroniser_studies as studies
from acausal.models.params.synchroniser import DESIGNS, ENGAGEMENT, GEOMETRY

SIM = dict(rtol=1e-8, atol=1e-10, max_step=5e-4)


@pytest.fixture(scope="module")
def cm():
    return ac.compile_model(se.model(gear=3, shift="up"))


def entered(res, phase):
    return next(e.t for e in res.events if e.component == "sync" and e.to_mode == phase)


def sync_time_by_hand(gear, shift, t_contact, p=ENGAGEMENT, g=GEOMETRY):
    """Synchronisation time from the contact instant: the blocked sleeve passes F(t) - F_det(s_ring) to the
    cone, F(t) = F_max min(t / t_rise, 1); drag alone acts before the contact. Integrated by hand."""
    w0, wh = p.speeds(gear, shift)
    J, Td = p.J_free(gear), p.drag_torque
    x = g.s_ring / g.s_detent
    f_det = g.F_detent * x * math.exp((1 - x * x) / 2)
    k = g.mu_cone * g.r_cone / math.sin(g.alpha_cone)
    dw0 = w0 - Td * t_contact / J - wh
    sig = 1.0 if dw0 > 0 else -1.0

    def impulse(t):                      # integral of (k F_ax + sig T_d) from t_contact to t
        def F_int(tt):                   # integral of F from 0 to tt
            tr = p.t_rise
            return p.F_max * (tt * tt / (2 * tr) if tt < tr else tr / 2 + (tt - tr))
        return k * (F_int(t) - F_int(t_contact) - f_det * (t - t_contact)) + sig * Td * (t - t_contact)

    return brentq(lambda t: impulse(t) - J * abs(dw0), t_contact, t_contact + 1.0, xtol=1e-14) - t_contact


def test_every_gear_up_and_down_engages_with_the_closed_form_time(cm):
    for shift, gear in studies.SHIFTS:
        w0, wh = ENGAGEMENT.speeds(gear, shift)
        res = ac.simulate(cm, 0.3, params={"free_side.J": ENGAGEMENT.J_free(gear), "free_side.w_start": w0,
                                           "hub_speed.k": wh}, **SIM)
        seq = [e.to_mode for e in res.events if e.component == "sync"]
        assert seq == ["synchronising", "unblocking", "second_free_fly", "indexing", "meshing", "engaged"], \
            (shift, gear, seq)
        assert res["sync.clash"][-1] == 0.0
        assert res["sync.sigma"][-1] == (1.0 if shift == "up" else -1.0)
        t_c = entered(res, "synchronising")
        ts = entered(res, "unblocking") - t_c
        assert ts == pytest.approx(sync_time_by_hand(gear, shift, t_c), rel=1e-4), (shift, gear)
        # locked: equal speeds up to the solver's tolerance (rtol 1e-8 on states of ~1e2)
        assert abs(res["sync.w_rel"][-1]) < 1e-6 * wh and res["free_side.w"][-1] == pytest.approx(wh, rel=1e-6)


def test_simulation_starts_at_the_parameter_speeds(cm):
    res = ac.simulate(cm, 0.002, params={"free_side.w_start": 321.0, "hub_speed.k": 123.0}, **SIM)
    assert res["free_side.w"][0] == pytest.approx(321.0, rel=1e-14) and np.allclose(res["hub.w"], 123.0)


def test_energy_balance_of_a_whole_engagement(cm):
    res = ac.simulate(cm, 0.12, **SIM)
    g, t = GEOMETRY, res.t

    def work(p):
        return cumulative_trapezoid(p, t, initial=0.0)[-1]

    w_fork = work(res["fork.f"] * res["sync.v"])
    w_hub = work(-res["hub.flange.tau"] * res["hub.w"])
    w_drag = work(-ENGAGEMENT.drag_torque * res["free_side.w"])
    meshed = np.isin(np.asarray(res.modes["sync"]), ["meshing", "engaged"])

    def stored(k):
        x = res["sync.s"][k] / g.s_detent
        e_det = g.F_detent * g.s_detent * math.exp(0.5) * (1 - math.exp(-x * x / 2))
        e_teeth = 0.5 * g.c_teeth * (res["sync.phi_rel"][k] - res["sync.phi_lock"][k]) ** 2 * meshed[k]
        m_s = g.m_sleeve + ENGAGEMENT.m_fork                   # the fork moves with the sleeve
        return (0.5 * ENGAGEMENT.J_free(3) * res["free_side.w"][k] ** 2 + 0.5 * m_s * res["sync.v"][k] ** 2
                + 0.5 * g.J_ring * (res["hub.w"][k] + res["sync.w_ring"][k]) ** 2 + e_det + e_teeth)

    dissipated = work(res["sync.loss_power"]) + res["sync.E_impact"][-1]
    assert entered(res, "engaged") < 0.1 and dissipated > 40.0
    assert abs(w_fork + w_hub + w_drag - (stored(-1) - stored(0)) - dissipated) < 2e-3 * dissipated


def test_pressure_actuation_is_pressure_times_area():
    cmp = ac.compile_model(se.model(gear=2, shift="up", actuation="pressure"))
    res = ac.simulate(cmp, 0.1, **SIM)
    late = res.t > ENGAGEMENT.t_rise
    assert np.allclose(res["fork.f"][late], ENGAGEMENT.p_max * ENGAGEMENT.A_piston, rtol=1e-12)
    assert "engaged" in set(res.modes["sync"])


def test_bad_arguments_are_parameter_errors():
    with pytest.raises(ParameterError, match="upshift preselects gears 2-6"):
        se.model(gear=1, shift="up")
    with pytest.raises(ParameterError, match="downshift"):
        se.model(gear=6, shift="down")
    with pytest.raises(ParameterError, match="actuation"):
        se.model(actuation="magic")


def test_cli_runs_the_model(tmp_path):
    assert main(["run", "acausal.models.synchroniser_engagement", "--arg", "gear=2", "--out", str(tmp_path),
                 "--no-progress"]) == EXIT_OK
    assert (tmp_path / "synchroniser_engagement.csv").exists()
    assert (tmp_path / "synchroniser_engagement.html").exists()


def test_actuation_model_with_the_real_synchroniser_load():
    cma = ac.compile_model(actuation.model(synchroniser=True))
    res = ac.simulate(cma, 0.45, method="BDF", rtol=1e-6, max_step=1e-3)
    seq = [e.to_mode for e in res.events if e.component == "sync"]
    assert seq == ["synchronising", "unblocking", "second_free_fly", "indexing", "meshing", "engaged",
                   "disengaging", "neutral"]
    # Radau (the model's RUN method until BDF was compiled): a solenoid-delay guard lands exactly on a step
    # end, which used to break scipy's root bracket (one guard value per instant now); the same phase
    # sequence at the same instants
    rad = ac.simulate(cma, 0.45, method="Radau", rtol=1e-6, max_step=1e-3)
    assert [e.to_mode for e in rad.events if e.component == "sync"] == seq
    t_bdf = [e.t for e in res.events if e.component == "sync"]
    t_rad = [e.t for e in rad.events if e.component == "sync"]
    assert np.allclose(t_rad, t_bdf, atol=2e-4)
    # the fork stops on the synchroniser (end stop 10.4 mm), not on the cylinder's own stop (9 mm before)
    eng = np.asarray(res.modes["sync"]) == "engaged"
    assert np.allclose(res["shift.piston.s"][eng], GEOMETRY.s_end, atol=1e-9)
    # the synchroniser slows the fork: it reaches the ring later than in free travel it passes 3 mm
    free = ac.simulate(ac.compile_model(actuation.model()), 0.2, **{k: v for k, v in actuation.RUN.items()
                                                                     if k not in ("plot", "t_end")})
    t_free = free.t[np.argmax(free["shift.piston.s"] >= GEOMETRY.s_end - 1.4e-3)]
    assert entered(res, "engaged") > t_free


# -- quick studies ------------------------------------------------------------------------------------------
def test_study_gears_quick_matches_d7_and_writes_reports(tmp_path):
    tab = studies.gears(out=tmp_path, quick=True)
    assert list(tab["status"]) == ["ok", "ok"]
    # D7 at full force and the initial slip; the drag acting before the contact and the force ramp (both
    # integrated exactly in test_every_gear_...) shift the simulated time by a few per mille here
    assert np.allclose(tab["t_sync"], tab["t_sync_D7"], rtol=0.01)
    for ext in ("md", "html"):
        assert (tmp_path / f"gears.{ext}").read_text().count("t_sync") >= 1
    assert (tmp_path / "gears_0.png").stat().st_size > 1000


def test_study_hub_speed_quick_energy_scales_with_slip_squared():
    tab = studies.hub_speed(quick=True)
    ratio = tab["hub_speed.k"].iloc[1] / tab["hub_speed.k"].iloc[0]
    assert tab["E_sync"].iloc[1] / tab["E_sync"].iloc[0] == pytest.approx(ratio ** 2, rel=0.03)
    assert tab["t_sync"].iloc[1] / tab["t_sync"].iloc[0] == pytest.approx(ratio, rel=0.03)


def test_study_pressure_quick_time_falls_with_pressure():
    tab = studies.pressure(quick=True)
    assert tab["t_sync"].iloc[1] < tab["t_sync"].iloc[0]
    p = tab["p_max"]
    # full-force D7 part scales as 1/p (ramp and detent aside): within 10 %
    assert tab["t_sync"].iloc[0] / tab["t_sync"].iloc[1] == pytest.approx(p.iloc[1] / p.iloc[0], rel=0.10)


def test_study_dimensionless_quick_simulated_block_or_clash_follows_the_boundary(tmp_path):
    table, sims = studies.dimensionless(out=tmp_path, quick=True)
    assert np.allclose(table["tau_cone_dimless"], table["mu_cone"] / np.sin(np.radians(table["alpha_deg"])))
    assert list(sims["clash"] == 1.0) == list(sims["predicted_ratio"] < 1.0)
    assert set(sims["predicted_ratio"] < 1.0) == {True, False}
    assert (tmp_path / "dimensionless.html").exists()


def test_study_alignment_quick_indexing_rotation_follows_the_chamfer():
    tab = studies.alignment(quick=True)
    g = GEOMETRY
    # indexing ends when the chamfer has turned the gear by (1 - dog_offset) * w_dog at r_dog: the rotation
    # over the phase is at least that (the gear may run on a little within the step that crosses it)
    rigid = g.w_dog * (1 - tab["sync.dog_offset"]) / g.r_dog
    assert np.all(tab["dphi_index"] >= rigid - 1e-9) and np.all(tab["dphi_index"] <= 1.02 * rigid + 1e-4)
    assert np.all(np.diff(tab["t_index"]) < 0)


def test_study_chapter7_quick_larger_cone_is_faster():
    agg, detail = studies.chapter7(quick=True)
    t = dict(zip(detail["design"], detail["t_sync"]))
    # t_sync ~ 1 / r_cone: the larger cone is 22/27.5 as long (within the ramp's share)
    assert t["larger_cone"] / t["baseline"] == pytest.approx(22 / 27.5, rel=0.03)
    m = dict(zip(agg["design"], agg["margin"]))
    assert m["chamfer"] < m["baseline"] < m["larger_cone"]
    assert list(agg["design"]) == [k for k, _ in DESIGNS.items()]
