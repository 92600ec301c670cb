"""The clutch and synchroniser actuation models (thesis ch. 3) against force balances and closed forms.

Checks: steady clutch pressure on the VFS line of dct_physics.md section 3.3 (and line pressure above
saturation), the clutch normal force F_n = p*A_p - F_rs0 - k_rs*x of section 3.4, the fill phase (no normal
force until the clearance is taken up) and the actuation delay, volume conservation in the clutch circuit, the
orifice-limited fork speed of the shift cylinder, exact switching delays, trapped-oil holding, and that both
models run from the command line and write their plots. The parameters are the placeholders of
acausal.models.params.hydraulics (`ClutchHydraulics`); the expected values are computed here from them.
"""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson
from scipy.optimize import brentq

import acausal as ac
from acausal.cli import main as cli_main
from acausal.models import clutch_hydraulics as ch
from acausal.models import synchroniser_actuation as sa
from acausal.models.params.hydraulics import HYDRAULICS as P


def run_settings(mod, **over):
    run = {k: v for k, v in mod.RUN.items() if k != "plot"}
    run.update(over)
    return run


def unique(res, *names):
    keep = np.r_[np.diff(res.t) > 0, True]
    return (res.t[keep],) + tuple(res[n][keep] for n in names)


# -- clutch hydraulics -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def steps():
    """The step scenarios (one compiled model; the step heights are run-time parameters)."""
    cm = ac.compile_model(ch.scenario("step_0.7A_1.4A"))
    out = {}
    for i in (0.6, 0.7, 1.4):
        out[i] = ac.simulate(cm, **run_settings(ch, t_end=0.7, params={"command1.height": i, "command2.height": i}))
    return out


@pytest.mark.parametrize("i", [0.6, 0.7, 1.4])
def test_steady_clutch_pressure_follows_the_vfs_line(steps, i):
    res = steps[i]
    assert res.success
    for k in (1, 2):
        p = res.final(f"clutch{k}.chamber.p")
        if i < 0.9:                                   # inside the regulating range
            s = res.final(f"vfs{k}.spool.s")
            assert abs(s) < 1e-5
            tol = P.vfs.k * abs(s) / P.vfs.A_fb + 1e-4 * P.line_pressure
            assert abs(p - P.vfs.regulated_pressure(i)) <= tol
        else:                                         # saturated: the valve passes the line pressure
            assert p == pytest.approx(P.line_pressure, rel=1e-3)


@pytest.mark.parametrize("i", [0.6, 0.7, 1.4])
def test_steady_normal_force_balance(steps, i):
    """F_n = p*A_p - F_rs0 - k_rs*x, and the pack law F_n = k1*d + k3*d**3 at d = x - x_gap."""
    res = steps[i]
    for k, c in ((1, P.clutch1), (2, P.clutch2)):
        p, x, fn = (res.final(f"clutch{k}.chamber.p"), res.final(f"pack{k}.x"), res.final(f"pack{k}.f_n"))
        assert fn == pytest.approx(p * c.A_p - c.F_rs0 - c.k_rs * x, rel=1e-5)
        x_expected = brentq(lambda x: p * c.A_p - c.F_rs0 - c.k_rs * x - c.k1 * (x - c.x_gap)
                            - c.k3 * (x - c.x_gap) ** 3, c.x_gap, c.stroke)
        assert x == pytest.approx(x_expected, rel=1e-6)


def test_normal_force_grows_with_current(steps):
    f = [steps[i].final("pack1.f_n") for i in (0.6, 0.7, 1.4)]
    assert 0 < f[0] < f[1] < f[2]


@pytest.mark.parametrize("k, t0", [(1, 0.05), (2, 0.35)])
def test_fill_phase_and_delay(steps, k, t0):
    res = steps[0.7]
    c = P.clutch1 if k == 1 else P.clutch2
    t, x, p, fn = unique(res, f"pack{k}.x", f"clutch{k}.chamber.p", f"pack{k}.f_n")
    # no normal force while the clearance is being taken up (the fill phase); at the contact instant itself
    # x equals x_gap only to round-off (1e-18 m), so points within 1e-12 m of it are not "inside the gap"
    assert np.all(fn[x < c.x_gap - 1e-12] == 0.0)
    t_fill_start = t[np.argmax(x > 0.05 * c.x_gap)]
    t_fill_end = t[np.argmax(x >= c.x_gap)]
    assert t_fill_end - t_fill_start > 0.01
    # during the fill the pressure holds near the return-spring pressure, far below the regulated one
    filling = (t > t_fill_start + 2e-3) & (t < t_fill_end - 2e-3)
    p_final = res.final(f"clutch{k}.chamber.p")
    assert np.all(p[filling] < 0.5 * p_final)
    assert np.all(p[filling] > 0.5 * c.F_rs0 / c.A_p)
    # delay: nothing moves before the delayed current reaches the magnet threshold (0.2 A after the lag chain)
    assert t_fill_start > t0 + 0.5 * P.vfs.T_d
    i_mag = unique(res, f"vfs{k}.magnet.i")[1]
    assert np.all(x[i_mag < 0.15] <= 1e-12)


def test_clutch_circuit_conserves_volume(steps):
    """Flow through the feed orifice = piston displacement + oil compressed in the chamber."""
    res = steps[0.7]
    c = P.clutch1
    t, q, p, dp, s = unique(res, "feed1.q", "clutch1.chamber.p", "der(clutch1.chamber.p)", "clutch1.piston.s")
    fed = cumulative_simpson(q, x=t, initial=0.0)
    stored = c.A_p * (s - s[0]) + cumulative_simpson((c.V_dead + c.A_p * s) / P.fluid.beta * dp, x=t, initial=0.0)
    assert np.max(np.abs(fed - stored)) <= 1e-3 * fed[-1]


def test_ramp_scenario_ends_where_the_saturated_step_does(steps):
    cm = ac.compile_model(ch.scenario("ramp"))
    res = ac.simulate(cm, **run_settings(ch, t_end=0.7))
    assert res.success
    for k in (1, 2):
        assert res.final(f"pack{k}.f_n") == pytest.approx(steps[1.4].final(f"pack{k}.f_n"), rel=1e-4)
    t, fn = unique(res, "pack1.f_n")
    ramping = (t > 0.15) & (t < 0.30)
    assert np.all(np.diff(fn[ramping]) > -1.0)       # the clamp force follows the rising current


def test_unknown_scenario_or_command_kind():
    with pytest.raises(ac.ModelError, match="no scenario"):
        ch.scenario("step_2A")
    with pytest.raises(ac.ModelError, match="not 'step' or 'ramp'"):
        ch.model(command1=("sine", 1.0))


# -- synchroniser actuation ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def shift():
    """RUN's settings, output every 1 ms (RUN has no step limit: in the hold phases a step spans up to 0.16 s)."""
    cm = ac.compile_model(sa.model())
    return ac.simulate(cm, **run_settings(sa, t_end=0.75, n_points=751))


def window(t, lo, hi):
    """The output rows in (lo, hi], at least one per 2 ms of it (so that a test over them cannot pass empty)."""
    inside = (t > lo) & (t <= hi)
    assert inside.sum() >= (hi - lo) / 2e-3
    return inside


def test_solenoids_switch_after_their_exact_delays(shift):
    v = P.onoff
    for name, (t_on, t_off) in sa.SCHEDULE.items():
        ev = [(e.t, e.to_mode) for e in shift.events if e.component == name]
        assert [m for _, m in ev] == ["switching_on", "on", "switching_off", "off"], name
        assert [tt for tt, _ in ev] == pytest.approx([t_on, t_on + v.t_on, t_off, t_off + v.t_off], abs=1e-9)


def test_fork_travels_stop_to_stop(shift):
    sc = P.shift
    t, s, v = unique(shift, "shift.piston.s", "shift.piston.v")
    # nothing moves before the fill valve has opened (command + switching delay)
    assert np.all(np.abs(s[t < sa.SCHEDULE["fill_a"][0] + P.onoff.t_on]) <= 1e-9)
    at = lambda tq: np.interp(tq, t, s)                                      # noqa: E731
    # gear A engaged: on its stop, pressed into it by the line pressure on A_a (stop stiffness c_stop)
    assert at(0.29) == pytest.approx(sc.s_max + P.line_pressure * sc.A_a / sc.c_stop, rel=1e-4)
    # through neutral to gear B
    assert at(0.69) == pytest.approx(sc.s_min - P.line_pressure * sc.A_b / sc.c_stop, rel=1e-4)


def test_fork_speed_is_limited_by_the_three_orifices_in_series(shift):
    """While travelling, the same flow q passes the sequencer, a fill and a vent valve (all of area A_max):
    P_line = 3*rho*q**2/(2*Cd**2*A_max**2) + d*q/A**2 (the fork's viscous load), v = q/A."""
    v, sc, rho = P.onoff, P.shift, P.fluid.rho
    q = brentq(lambda q: 3 * rho * q ** 2 / (2 * v.Cd ** 2 * v.A_max ** 2) + sc.d * q / sc.A_a ** 2
               - P.line_pressure, 0.0, 1e-3)
    t, vel = unique(shift, "shift.piston.v")
    cruising = window(t, 0.08, 0.12)
    assert np.all(np.abs(vel[cruising] - q / sc.A_a) <= 1e-3 * q / sc.A_a)
    cruising_back = window(t, 0.40, 0.45)
    assert np.all(np.abs(vel[cruising_back] + q / sc.A_b) <= 1e-3 * q / sc.A_b)


def test_trapped_oil_holds_the_fork(shift):
    t, pa, pb = unique(shift, "shift.chamber_a.p", "shift.chamber_b.p")
    hold = window(t, 0.23, 0.30)                                             # all four valves closed
    assert np.ptp(pa[hold]) <= 1e-6 * P.line_pressure
    assert pa[hold][0] == pytest.approx(P.line_pressure, rel=1e-3)           # pushed against the stop at line p
    assert np.max(np.abs(pb[hold])) <= 1e-3 * P.line_pressure               # vented side at tank pressure
    end = window(t, 0.72, 0.75)                                              # sequencer off: the gallery vents
    assert np.max(np.abs(unique(shift, "gallery.p")[1][end])) <= 1e-3 * P.line_pressure


# -- command line ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("module", ["acausal.models.clutch_hydraulics", "acausal.models.synchroniser_actuation"])
def test_runs_from_the_command_line_and_saves_plots(tmp_path, module):
    assert cli_main(["run", module, "--out", str(tmp_path)]) == 0
    name = {"acausal.models.clutch_hydraulics": "clutch_hydraulics",
            "acausal.models.synchroniser_actuation": "synchroniser_actuation"}[module]
    assert (tmp_path / f"{name}.csv").exists() and (tmp_path / f"{name}.html").exists()
    mod = ch if "clutch" in module else sa
    pngs = sorted(tmp_path.glob(f"{name}_plot*.png"))
    assert len(pngs) == len(mod.RUN["plot"]) and all(p.stat().st_size > 5000 for p in pngs)
    assert math.isfinite(float(open(tmp_path / f"{name}.csv").read().splitlines()[-1].split(",")[1]))
