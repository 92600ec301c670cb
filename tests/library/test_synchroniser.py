"""acausal.library.synchroniser against closed forms (shared/physics/dct_physics.md sections 2.3 and 4):
D4-D6 cone and index torques, D7 synchronisation time and D8 cone energy from simulations at constant
force, D15 cone geometry constant, the blocking condition and the clash path, the unblocking chamfer
kinematics and its closed-form duration, engagement (equal speeds, torque on the teeth), the reverse path,
the energy balance of a whole engagement, friction tables, multi-cone, parameter checks and the defaults.
"""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import acausal as ac
from acausal.errors import ParameterError
from acausal.library.blocks import Constant
from acausal.library.rotational import ConstantTorque, Inertia, Speed
from acausal.library.synchroniser import (PHASES, Synchroniser, blocks, chamfer_factor, cone_torque, index_torque,
                                          mean_cone_radius)
from acausal.library.translational import Force
from acausal.models.params.synchroniser import GEOMETRY, SynchroniserGeometry

TIGHT = dict(rtol=1e-9, atol=1e-11, max_step=2e-4)
DEG = math.pi / 180
#: D6 generic synchroniser (INFERRED brass-cone values), no detent so the axial load is the applied force
D6 = dict(mu_cone=0.1, r_cone=0.035, alpha_cone=7 * DEG, r_chamfer=0.040, beta_chamfer=60 * DEG, mu_chamfer=0.1,
          F_detent=0.0, s_dog=8e-3, s_end=12e-3)
#: D4/D5: the Modelica_TDL cone with the 28 mm / 56 deg chamfers
D4 = dict(mu_cone=0.3, r_cone=0.022, alpha_cone=4.4381 * DEG, r_chamfer=0.028, beta_chamfer=56 * DEG,
          F_detent=0.0)


def rig(force, *, J=0.01, drag=1.0, name="rig", **sync):
    """hub at a prescribed speed (hub_speed.k) -- synchroniser -- gear inertia J with a drag torque -drag;
    the sleeve pushed by `force` (a number or an expression of time)."""
    m = ac.Model(name)
    hs = m.add(Constant("hub_speed", k=200.0))
    hub = m.add(Speed("hub", exact=True))
    sy = m.add(Synchroniser("sync", **sync))
    g = m.add(Inertia("gear", J=J))
    d = m.add(ConstantTorque("drag", tau_constant=-drag))
    f = m.add(Force("fork", f=force))
    m.connect(hs.y, hub.w_ref)
    m.connect(hub.flange, sy.hub)
    m.connect(sy.gear, g.flange_a)
    m.connect(g.flange_b, d.flange)
    m.connect(f.flange, sy.sleeve)
    return ac.compile_model(m)


def phase_times(res, comp="sync"):
    """{phase: time it was entered} from res.events."""
    return {e.to_mode: e.t for e in res.events if e.component == comp}


def in_phase(res, label, comp="sync"):
    return np.asarray(res.modes[comp]) == label


@pytest.fixture(scope="module")
def d6_rig():
    return rig(500.0, **D6)


@pytest.fixture(scope="module")
def d6_up(d6_rig):
    """D7 'drag assists': the gear 150 rad/s faster than the hub, drag slowing it."""
    return ac.simulate(d6_rig, 0.2, x0={"gear.w": 350.0}, **TIGHT)


# -- closed forms of the torque laws --------------------------------------------------------------------
def test_d4_d5_d6_torque_laws():
    assert cone_torque(1000.0, mu_cone=0.3, r_cone=0.022, alpha_cone=4.4381 * DEG) == pytest.approx(85.29, abs=5e-3)
    t1 = index_torque(1000.0, mu_chamfer=0.1, r_chamfer=0.028, beta_chamfer=56 * DEG)
    t3 = index_torque(1000.0, mu_chamfer=0.3, r_chamfer=0.028, beta_chamfer=56 * DEG)
    assert (t1, t3) == (pytest.approx(15.07, abs=5e-3), pytest.approx(8.72, abs=5e-3))
    assert 85.29 / t1 == pytest.approx(5.66, abs=5e-3) and 85.29 / t3 == pytest.approx(9.78, abs=5e-3)
    tc = cone_torque(500.0, mu_cone=0.1, r_cone=0.035, alpha_cone=7 * DEG)
    ti = index_torque(500.0, mu_chamfer=0.1, r_chamfer=0.040, beta_chamfer=60 * DEG)
    assert (tc, ti, tc / ti) == (pytest.approx(14.36, abs=5e-3), pytest.approx(9.03, abs=5e-3),
                                 pytest.approx(1.59, abs=5e-3))
    # the two written forms of the index torque (dct_physics.md 4.2) agree
    b, mu = 56 * DEG, 0.1
    assert chamfer_factor(mu, b) == pytest.approx((1 / math.tan(b) - mu) / (1 + mu / math.tan(b)), rel=1e-14)


def test_d15_cone_geometry_constant():
    # MapleSim cgeo = (do^3 - di^3) / (3 sin a (do^2 - di^2)) with diameters; ours with radii r = d/2
    do, di, a = 0.080, 0.070, 7 * DEG
    cgeo = (do ** 3 - di ** 3) / (3 * math.sin(a) * (do ** 2 - di ** 2))
    rm = mean_cone_radius(do / 2, di / 2)
    assert cgeo == pytest.approx(0.30816, abs=5e-6)
    assert cone_torque(1.0, mu_cone=1.0, r_cone=rm, alpha_cone=a) == pytest.approx(0.30816, abs=5e-6)
    with pytest.raises(ParameterError):
        mean_cone_radius(0.03, 0.04)


def test_simulated_torques_at_the_d4_d5_inputs():
    cm = rig(1000.0, **D4)
    for mu_i, t_i in ((0.1, 15.07), (0.3, 8.72)):
        res = ac.simulate(cm, 0.02, x0={"gear.w": 400.0}, params={"sync.mu_chamfer": mu_i}, **TIGHT)
        sync = in_phase(res, "synchronising")
        assert sync.sum() > 10
        assert np.allclose(res["sync.tau_cone"][sync], 85.29, atol=5e-3)
        assert np.allclose(res["sync.tau_index"][sync], t_i, atol=5e-3)
        assert np.allclose(res["sync.F_ax"][sync], 1000.0, rtol=1e-9)
        # the gear receives the cone torque (its deceleration), the sleeve stands still on the chamfers
        w = res["gear.w"][sync]
        slope = np.polyfit(res.t[sync], w, 1)[0]
        assert slope == pytest.approx(-(85.29 + 1.0) / 0.01, rel=1e-4)
        assert np.ptp(res["sync.s"][sync]) < 1e-12 and res["sync.s"][sync][0] == pytest.approx(3e-3, abs=1e-12)


# -- D7 and D8 from simulations ---------------------------------------------------------------------------
def test_d7_synchronisation_time_drag_assists(d6_up):
    ph = phase_times(d6_up)
    assert ph["unblocking"] - ph["synchronising"] == pytest.approx(0.0977, rel=1e-2)
    # exactly: the slip left when the sleeve meets the ring (drag alone acts before, 1 N m / 0.01 kg m**2)
    tc = cone_torque(500.0, mu_cone=0.1, r_cone=0.035, alpha_cone=7 * DEG)
    dw = 150.0 - 100.0 * ph["synchronising"]
    assert ph["unblocking"] - ph["synchronising"] == pytest.approx(0.01 * dw / (tc + 1.0), rel=1e-6)


def test_d7_synchronisation_time_drag_opposes(d6_rig):
    res = ac.simulate(d6_rig, 0.2, x0={"gear.w": 50.0}, **TIGHT)
    ph = phase_times(res)
    assert ph["unblocking"] - ph["synchronising"] == pytest.approx(0.1123, rel=1e-2)
    assert res["sync.sigma"][-1] == -1.0


def test_d8_cone_energy(d6_up):
    loss = cumulative_trapezoid(d6_up["sync.loss_power"] * in_phase(d6_up, "synchronising"), d6_up.t, initial=0)
    assert loss[-1] == pytest.approx(105.2, rel=1e-2)
    tc = cone_torque(500.0, mu_cone=0.1, r_cone=0.035, alpha_cone=7 * DEG)
    dw = 150.0 - 100.0 * phase_times(d6_up)["synchronising"]
    assert loss[-1] == pytest.approx(0.5 * 0.01 * dw ** 2 * tc / (tc + 1.0), rel=1e-4)


# -- the phase sequence, blocking and clash ----------------------------------------------------------------
def test_blocking_design_goes_through_every_phase_and_engages(d6_up):
    seq = [e.to_mode for e in d6_up.events if e.component == "sync"]
    assert seq == ["synchronising", "unblocking", "second_free_fly", "indexing", "meshing", "engaged"]
    assert set(d6_up.modes["sync"]) <= set(PHASES)
    # blocked while slipping: the sleeve does not move while w_rel falls
    sync = in_phase(d6_up, "synchronising")
    assert np.all(np.diff(d6_up["sync.w_rel"][sync]) < 0) and np.ptp(d6_up["sync.s"][sync]) < 1e-12
    assert np.all(d6_up["sync.tau_cone"][sync] > d6_up["sync.tau_index"][sync])
    assert d6_up["sync.clash"][-1] == 0.0


def test_engaged_means_equal_speeds_and_the_teeth_carry_the_torque(d6_up):
    eng = in_phase(d6_up, "engaged")
    late = eng & (d6_up.t > d6_up.t[eng][0] + 0.03)
    assert late.sum() > 10
    assert np.max(np.abs(d6_up["gear.w"][late] - d6_up["hub.w"][late])) < 1e-6
    # the teeth hold the drag torque (gear at constant speed: the hub drives it against its 1 N m drag, so the
    # gear lags and tau_teeth, positive when the gear leads, is -1 N m); the cone carries nothing
    assert np.allclose(d6_up["sync.tau_teeth"][late], -1.0, rtol=1e-5)
    assert np.allclose(d6_up["sync.phi_rel"][late] - d6_up["sync.phi_lock"][late], -1.0 / 1e6, rtol=1e-4)
    assert np.all(d6_up["sync.tau_cone"][late] == 0.0)
    assert np.allclose(d6_up["sync.s"][late], 12e-3, rtol=1e-12)


def test_no_slip_no_blocking(d6_rig):
    # gear and hub at the same speed and no drag: nothing indexes the ring, the sleeve goes straight through
    cm = rig(500.0, drag=0.0, **D6)
    res = ac.simulate(cm, 0.1, x0={"gear.w": 200.0}, **TIGHT)
    seq = [e.to_mode for e in res.events if e.component == "sync"]
    assert seq[:2] == ["synchronising", "second_free_fly"] and seq[-1] == "engaged"
    assert res["sync.sigma"][-1] == 0.0


def test_dog_backlash_lets_the_gear_fly_through_the_gap_until_the_teeth_touch():
    # engaged with a 0.02 rad backlash (an elasto-backlash, MSL ElastoBacklash law): the teeth mesh at the gap
    # centre with the slip the dog chamfer left (about -9 rad/s), the gear flies through the gap, bounces on
    # the flanks (d_teeth = 200: about critical damping of the contact, so the bounces die out) and comes to
    # rest on the coast flank carrying the drag: phi_rel - phi_lock = -b/2 - T_d/c_teeth, tau_teeth = -T_d
    cm = rig(500.0, **dict(D6, b_teeth=0.02, d_teeth=200.0))
    res = ac.simulate(cm, 0.45, x0={"gear.w": 350.0}, **TIGHT)
    assert res.modes["sync"][-1] == "engaged"
    rel = res["sync.phi_rel"] - res["sync.phi_lock"]
    assert rel[-1] == pytest.approx(-0.01 - 1.0 / 1e6, abs=1e-7)
    assert res["sync.tau_teeth"][-1] == pytest.approx(-1.0, rel=1e-4)
    meshed = np.isin(np.asarray(res.modes["sync"]), ["meshing", "engaged"])
    # inside the gap the teeth carry nothing (no damping torque either) and the gear (with its ring) flies
    # against the drag alone: a_rel = -T_d / (J + J_ring) (the hub turns at constant speed)
    free = meshed & (np.abs(rel) < 0.0099)
    assert free.sum() > 20
    assert np.all(res["sync.tau_teeth"][free] == 0.0)
    assert np.allclose(res["sync.a_rel"][free], -1.0 / (0.01 + 5e-4), rtol=1e-9)
    # the teeth touch at located events: each instant held twice, at |D| = b/2
    twice = np.flatnonzero((np.diff(res.t) == 0) & meshed[1:] & meshed[:-1])
    edge = twice[np.abs(np.abs(rel[twice]) - 0.01) < 1e-9]
    assert len(edge) >= 2
    # and a contact never pulls: in contact above the gap tau >= 0, below tau <= 0
    assert np.all(res["sync.tau_teeth"][meshed & (rel > 0.01)] >= 0)
    assert np.all(res["sync.tau_teeth"][meshed & (rel < -0.01)] <= 0)


def test_a_design_that_does_not_block_clashes():
    # a flat cone (alpha 30 deg, mu 0.05) against a 40 deg chamfer: tau_cone/tau_index < 1
    bad = dict(D6, mu_cone=0.05, alpha_cone=30 * DEG, beta_chamfer=40 * DEG)
    assert not blocks(**{k: bad[k] for k in ("mu_cone", "r_cone", "alpha_cone", "mu_chamfer", "r_chamfer",
                                             "beta_chamfer")})
    res = ac.simulate(rig(500.0, **bad), 0.1, x0={"gear.w": 350.0}, **TIGHT)
    seq = [(e.to_mode, e.guard) for e in res.events if e.component == "sync"]
    assert [s for s, _ in seq] == ["synchronising", "clash", "tooth_clash"]
    assert seq[1][1] == "index torque exceeds cone torque"
    assert res["sync.clash"][-1] == 1.0 and "engaged" not in set(res.modes["sync"])
    # clash is entered at the contact instant: the sleeve never rests on the chamfers
    ph = phase_times(res)
    assert ph["clash"] == ph["synchronising"]
    # in clash the sleeve slides through the ring chamfer with a constant acceleration (closed form: the
    # ring's inertia, turned back at tan(beta)/r per metre, and the net chamfer torque resist it)
    cl = in_phase(res, "clash")
    tb, r = math.tan(40 * DEG), 0.040
    lever = r * chamfer_factor(0.1, 40 * DEG) - cone_torque(1.0, mu_cone=0.05, r_cone=0.035, alpha_cone=30 * DEG)
    f_ax_per_a = 5e-4 * tb / (r * lever)
    i = np.nonzero(cl)[0][len(np.nonzero(cl)[0]) // 2]
    v = res["sync.v"][i]
    a_expected = (500.0 - 100.0 * v) / (0.05 + f_ax_per_a)
    assert res["sync.a"][i] == pytest.approx(a_expected, rel=1e-6)
    # and the slip is still there when the sleeve reaches the dog teeth
    assert abs(res["sync.w_rel"][cl][-1]) > 50


def test_unblocking_follows_the_chamfer_kinematics_and_its_closed_form_duration():
    # no damping, no detent: sleeve and (gear + ring) move with constant acceleration along the chamfer:
    # a * (m + (J + J_ring) tan(beta) / (r**2 g)) = F + T_d / (r g),  g = (1 - mu tan b) / (mu + tan b)
    cm = rig(500.0, **dict(D6, d_sleeve=0.0))
    res = ac.simulate(cm, 0.2, x0={"gear.w": 350.0}, **TIGHT)
    ub = in_phase(res, "unblocking")
    s, phi = res["sync.s"][ub], res["sync.phi_rel"][ub]
    tb, r = math.tan(60 * DEG), 0.040
    assert np.allclose(r * (phi - phi[0]), -1.0 * tb * (s - s[0]), atol=1e-12)   # sigma = +1
    g = chamfer_factor(0.1, 60 * DEG)
    a = (500.0 + 1.0 / (r * g)) / (0.05 + (0.01 + 5e-4) * tb / (r ** 2 * g))
    h = 1e-3 / tb                                     # axial depth of the ring chamfer face
    ph = phase_times(res)
    assert ph["second_free_fly"] - ph["unblocking"] == pytest.approx(math.sqrt(2 * h / a), rel=1e-4)
    assert np.allclose(res["sync.tau_index"][ub], g * r * res["sync.F_ax"][ub], rtol=1e-12)


def test_dog_alignment_sets_the_indexing_travel():
    # a stiff contact and a slow sleeve (heavy damping) approach the rigid chamfer: the sleeve slides
    # (1 - dog_offset) * w_dog / tan(beta_dog) down the face while the gear turns out of the way
    cm = rig(500.0, **dict(D6, c_dog=1e9, d_sleeve=2000.0))
    travel = {}
    for u in (0.0, 0.5, 0.9):
        res = ac.simulate(cm, 0.3, x0={"gear.w": 350.0}, params={"sync.dog_offset": u}, **TIGHT)
        assert "engaged" in phase_times(res)
        idx = in_phase(res, "indexing")
        travel[u] = res["sync.s"][idx][-1] - 8e-3
        rigid = (1 - u) * 1e-3 / math.tan(56 * DEG)
        # the compliance lets the sleeve go deeper by the penetration, at most max(F_ax) / c_dog
        assert rigid <= travel[u] <= rigid + np.max(res["sync.F_ax"][idx]) / 1e9 + 1e-9
        assert travel[u] == pytest.approx(rigid, rel=0.02, abs=2e-6)
        # the index torque of the dog chamfer is the chamfer law on the contact force
        assert np.allclose(res["sync.tau_index"][idx], res["sync.F_ax"][idx] * 0.028 * chamfer_factor(0.1, 56 * DEG),
                           rtol=1e-12)
    assert travel[0.0] > travel[0.5] > travel[0.9]


def test_reverse_path_back_to_neutral(d6_rig):
    # push until engaged, then pull the sleeve back for 20 ms, then let go
    f = ac.Piecewise((500.0, ac.t < 0.15), (-150.0, ac.t < 0.17), (0.0, True))
    cm = rig(f, **D6)
    res = ac.simulate(cm, 0.25, x0={"gear.w": 350.0}, **TIGHT)
    seq = [e.to_mode for e in res.events if e.component == "sync"]
    assert seq[-3:] == ["engaged", "disengaging", "neutral"], seq
    # in neutral the gear is free again: only the drag decelerates it, w_rel falls at T_d / J
    neu = in_phase(res, "neutral") & (res.t > phase_times(res)["neutral"] + 1e-3)
    assert np.polyfit(res.t[neu], res["sync.w_rel"][neu], 1)[0] == pytest.approx(-1.0 / 0.01, rel=1e-4)
    assert np.all(res["sync.tau_teeth"][neu] == 0.0)


# -- energy balance ----------------------------------------------------------------------------------------
def test_energy_balance_of_a_whole_engagement(d6_up):
    res, m, jr = d6_up, 0.05, 5e-4
    t = res.t

    def work(p):
        return cumulative_trapezoid(p, t, initial=0.0)[-1]

    w_fork = work(res["fork.f"] * res["sync.v"])
    w_hub = work(-res["hub.flange.tau"] * res["hub.w"])       # power the speed source delivers
    w_drag = work(-1.0 * res["gear.w"])
    meshed = np.isin(np.asarray(res.modes["sync"]), ["meshing", "engaged", "disengaging"])

    def stored(k):
        x = res["sync.s"][k] / 1e-3
        e_det = 0.0 * x                                          # F_detent = 0 in D6
        e_teeth = 0.5 * 1e6 * (res["sync.phi_rel"][k] - res["sync.phi_lock"][k]) ** 2 * meshed[k]
        return (0.5 * 0.01 * res["gear.w"][k] ** 2 + 0.5 * m * res["sync.v"][k] ** 2
                + 0.5 * jr * (res["hub.w"][k] + res["sync.w_ring"][k]) ** 2 + e_teeth + e_det)

    dissipated = work(res["sync.loss_power"]) + res["sync.E_impact"][-1]
    balance = w_fork + w_hub + w_drag - (stored(-1) - stored(0)) - dissipated
    assert dissipated > 100.0
    assert abs(balance) < 1e-3 * dissipated


# -- friction tables, multi-cone, temperature ---------------------------------------------------------------
def test_temperature_and_slip_tables_scale_the_cone_friction():
    cm = rig(500.0, mu_cone_temperature=((313.15, 1.2), (393.15, 0.8)), mu_cone_slip=((0.0, 1.1), (200.0, 0.9)),
             **D6)
    for T in (313.15, 353.15):
        res = ac.simulate(cm, 0.02, x0={"gear.w": 350.0}, params={"sync.T_oil": T}, **TIGHT)
        sync = in_phase(res, "synchronising")
        w = res["sync.w_rel"][sync]
        f_t = 1.2 if T == 313.15 else 1.0
        f_w = 1.1 + (0.9 - 1.1) * w / 200.0
        expected = cone_torque(500.0, mu_cone=0.1 * f_t, r_cone=0.035, alpha_cone=7 * DEG) * f_w
        assert np.allclose(res["sync.tau_cone"][sync], expected, rtol=1e-9)


def test_multi_cone_multiplies_the_cone_torque(d6_rig):
    res = ac.simulate(d6_rig, 0.1, x0={"gear.w": 350.0}, params={"sync.n_cones": 3.0}, **TIGHT)
    ph = phase_times(res)
    tc = 3 * cone_torque(500.0, mu_cone=0.1, r_cone=0.035, alpha_cone=7 * DEG)
    dw = 150.0 - 100.0 * ph["synchronising"]
    assert ph["unblocking"] - ph["synchronising"] == pytest.approx(0.01 * dw / (tc + 1.0), rel=1e-6)


# -- parameters ----------------------------------------------------------------------------------------------
def test_defaults_are_the_placeholder_record_and_work_alone():
    sy = Synchroniser("sync")
    assert {k: sy.value(k) for k in GEOMETRY.kwargs()} == GEOMETRY.kwargs()
    assert set(GEOMETRY.kwargs()) == set(sy.declarations(ac.Parameter))
    for k, d in sy.declarations(ac.Parameter).items():
        assert "PLACEHOLDER" in d.doc, k


def test_impossible_geometry_is_a_parameter_error_naming_component_and_parameter():
    with pytest.raises(ParameterError) as exc:
        Synchroniser("s3", s_dog=3.2e-3)
    assert "s3" in str(exc.value) and "s3.s_dog" in str(exc.value) and "Hint" in str(exc.value)
    with pytest.raises(ParameterError, match="s3.dog_side"):
        Synchroniser("s3", dog_side=0.5)
    with pytest.raises(ParameterError, match="self-locking"):
        Synchroniser("s3", mu_chamfer=0.9)
    with pytest.raises(ParameterError, match="mu_cone_temperature"):
        Synchroniser("s3", mu_cone_temperature=((350.0, 1.0), (300.0, 1.1)))
    with pytest.raises(ParameterError, match="positive"):
        Synchroniser("s3", mu_cone_slip=((0.0, 1.0), (100.0, 0.0)))


def test_runtime_parameter_bounds_are_checked(d6_rig):
    with pytest.raises(ParameterError, match="sync.alpha_cone"):
        ac.simulate(d6_rig, 0.01, x0={"gear.w": 350.0}, params={"sync.alpha_cone": 0.0})


def test_record_designs_are_valid_geometries():
    from acausal.models.params.synchroniser import DESIGNS
    for name, geo in DESIGNS.items():
        assert isinstance(geo, SynchroniserGeometry)
        Synchroniser(name, **geo.kwargs())               # raises if the geometry is impossible
