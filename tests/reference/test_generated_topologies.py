"""Generated topologies: random connected rotational models built from the public library.

A case is a chain of 1-4 inertias. Between neighbours sits a coupling (SpringDamper, ElastoBacklash, IdealGear,
LossyGear or Clutch); each inertia may be tied to ground (Fixed through a SpringDamper / ElastoBacklash /
Clutch, or a Brake); torque sources (A + B sin(2 pi f t)) and at most one filtered Speed source drive inertias.
Clutches and brakes get a normal-force signal (blocks.Sine, which may go negative: free phases). Parameters are
drawn from valid ranges, and with some probability one parameter is made invalid.

Contract of every case:

* a valid case (no invalid parameter) compiles and simulates to t_end with finite results, and the energy
  balance holds: source work = (kinetic + elastic energy gained) + dissipated energy (loss_power
  integrated), within 1e-4 of the energy turned over (Simpson's rule between events on a 20 kHz output grid,
  a piece between events of fewer than 3 points run again with 4 more inside it; solver rtol 1e-7), and no
  dissipative element's loss power is below -(1e-9 turnover + 1e-15 W): no valid model is rejected;
* a case with an invalid parameter raises an error of the acausal.errors hierarchy whose message names one of
  the model's components.

Never another exception type, never a hang: each case runs under a 60 s SIGALRM guard (tests/conftest.py).

Found here and fixed (each shown by a test at the end of this file or in tests/core): a unit-efficiency
LossyGear whose driving-side relation the compiler evaluated at tau = 0 (test_relations_in_loops.py); the
MSL's unit-efficiency switch with tau_bf1 != tau_bf2, which can have no consistent value (LossyGear
docstring); a normal force of a few mN whose zero crossing fell inside one solver step, and a backlash
contact that began and ended inside one (test_guard_sampling.py: guards are sampled inside every step);
the "LossyGear energy balance" cases the generator used to tolerate were that missed contact (an
ElastoBacklash in contact held the spring energy that no torque had put in); a LossyGear or Clutch whose
motion a Speed source prescribes, stuck at t = 0 (non-finite constraint torque), and several friction
elements in one inconsistent loop (the mixed-system search now goes breadth first); a clutch of ~0 capacity
that stuck and broke away again at one instant, on a body held at rest by stuck gears, chattering on its
speed's round-off; a stuck clutch whose slip speed (not a state) its stick left at 5.7e-15 rad/s, creeping with
a negative loss power; the trapezoid rule's error on a two-point piece, which the quadrature estimate did
not see (the last cases of this file); and, from session 14's random run, a rank-deficient Newton block
whose minimum-norm projection crossed the kink of a lossy gear's loss to a point that does not solve (in a
segment and at an event point's observed values), two clutches whose normal forces rise from exactly 0 at
t = 0, engaged one per event instant and chattering free <-> stuck, and a normal force of amplitude 1e-12
fn_max whose fall to 0 just after the engagement was taken for round-off (REGRESSIONS).

Known limit, outside the drawn ranges: a normal force amplitude below 1e-12 fn_max (1e-155 N, say) together
with a torque of about 1e-61 N*m at t = 0 chatters at t = 0: the sticking decision changes within 1e-63 s,
below the resolution of the event instants. The generator draws amplitudes of 0 or >= 1e-12.

CI runs 100 derandomised cases (a fixed, reproducible sequence, about 30 s; every coupling, ground and source
kind and the invalid-parameter path occur in it, checked in the test on the cases it ran); `-m slow` runs 250
derandomised cases and 600 random ones.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_simpson

import acausal as ac
from acausal import errors
from acausal.library.blocks import Sine
from acausal.library.rotational import (Brake, Clutch, ElastoBacklash, Fixed, IdealGear, Inertia, LossyGear,
                                        Speed, SpringDamper, Torque)

T_END = 0.1
N_OUT = 2001                     # output points: dt = 5e-5 s
RUN = dict(rtol=1e-7, atol=1e-9)
ENERGY_TOL = 1e-4                # of the energy turned over
CASE_TIMEOUT = 60.0              # s, hang guard per case (not a speed claim)


# -- case description (plain data, so hypothesis can shrink and print it) ------------------------------------
def _positive(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def _params(draw, kind):
    """Parameters of one element, all valid."""
    if kind in ("SpringDamper", "ElastoBacklash"):
        p = {"c": draw(_positive(10.0, 1e4)), "d": draw(_positive(0.0, 20.0))}
        if kind == "ElastoBacklash":
            p["b"] = draw(st.sampled_from([0.0, draw(_positive(1e-3, 0.2))]))
        return p
    if kind == "IdealGear":
        return {"ratio": draw(st.sampled_from([-1, 1])) * draw(_positive(0.25, 4.0))}
    if kind == "LossyGear":
        eta1, eta2 = draw(_positive(0.5, 1.0)), draw(_positive(0.5, 1.0))
        bf1, bf2 = draw(_positive(0.0, 2.0)), draw(_positive(0.0, 2.0))
        return {"ratio": draw(_positive(0.25, 4.0)), "loss_table": ((0.0, eta1, eta2, bf1, bf2),)}
    if kind in ("Clutch", "Brake"):
        mu0 = draw(_positive(0.1, 0.6))
        return {"fn_max": draw(_positive(1.0, 200.0)), "mu_pos": ((0.0, mu0), (50.0, mu0 * draw(_positive(0.8, 1.2)))),
                # amplitude 0 or >= 1e-12: a normal force crossing 0 is found at any of these sizes
                # (test_small_normal_force_zero_crossing_is_found); below, see the module docstring
                "signal": {"amplitude": draw(st.one_of(st.just(0.0), _positive(1e-12, 1.0))), "f": draw(_positive(0.5, 20.0)),
                           "phase": draw(_positive(0.0, 6.28)), "offset": draw(_positive(-0.3, 1.0))}}
    raise AssertionError(kind)


#: (kind, parameter, invalid value) for the invalid draws
_INVALID = {"Inertia": [("J", -0.1)], "SpringDamper": [("c", -5.0), ("d", -1.0)],
            "ElastoBacklash": [("c", 0.0), ("b", -0.01), ("d", -1.0)], "IdealGear": [("ratio", 0.0)],
            "LossyGear": [("loss_table", ((0.0, 1.5, 1.0, 0.0, 0.0),)), ("loss_table", ((0.0, 0.0, 0.9, 0.1, 0.1),))],
            "Clutch": [("fn_max", -10.0), ("mu_pos", ((0.0, 0.3, 1.0),))],
            "Brake": [("fn_max", -10.0), ("peak", 0.5)]}


@st.composite
def cases(draw):
    n = draw(st.integers(1, 4))
    inertias = [{"J": draw(_positive(0.01, 1.0)), "w0": draw(_positive(-20.0, 20.0))} for _ in range(n)]
    couplings = []
    for _ in range(n - 1):
        kind = draw(st.sampled_from(["SpringDamper", "ElastoBacklash", "IdealGear", "LossyGear", "Clutch"]))
        couplings.append({"kind": kind, **draw(_params(kind))})
    grounds = []
    for k in range(n):
        kind = draw(st.sampled_from([None, None, "SpringDamper", "ElastoBacklash", "Clutch", "Brake"]))
        if kind is not None:
            grounds.append({"at": k, "kind": kind, **draw(_params(kind))})
    torques = [{"at": draw(st.integers(0, n - 1)), "A": draw(_positive(-20.0, 20.0)),
                "B": draw(_positive(0.0, 20.0)), "f": draw(_positive(0.5, 20.0))}
               for _ in range(draw(st.integers(0, 2)))]
    speed = None
    if draw(st.booleans()) and draw(st.booleans()):
        speed = {"at": draw(st.integers(0, n - 1)), "w": draw(_positive(-20.0, 20.0)),
                 "f_crit": draw(_positive(5.0, 50.0))}
    case = {"inertias": inertias, "couplings": couplings, "grounds": grounds, "torques": torques, "speed": speed,
            "invalid": None}
    if draw(st.integers(0, 4)) == 4:                                     # one parameter made invalid (1 in 5)
        slots = [("inertias", k, "Inertia") for k in range(n)]
        slots += [("couplings", k, c["kind"]) for k, c in enumerate(couplings)]
        slots += [("grounds", k, g["kind"]) for k, g in enumerate(grounds)]
        where, k, kind = draw(st.sampled_from(slots))
        name, value = draw(st.sampled_from(_INVALID[kind]))
        case[where][k] = {**case[where][k], name: value}
        case["invalid"] = (where, k, kind, name)
    return case


# -- building and checking ---------------------------------------------------------------------------------
def _element(kind, name, p):
    p = {k: v for k, v in p.items() if k not in ("kind", "at", "signal")}
    return {"SpringDamper": SpringDamper, "ElastoBacklash": ElastoBacklash, "IdealGear": IdealGear,
            "LossyGear": LossyGear, "Clutch": Clutch, "Brake": Brake}[kind](name, **p)


def build(case):
    """The model and its bookkeeping: (model, names of components, energy terms)."""
    m = ac.Model("generated")
    js = [m.add(Inertia(f"j{k}", J=i["J"])) for k, i in enumerate(case["inertias"])]
    book = {"inertias": [(f"j{k}", i["J"]) for k, i in enumerate(case["inertias"])], "springs": [], "losses": [],
            "sources": []}

    def signal_for(el, p, name):
        if "signal" in p:
            s = m.add(Sine(f"{name}_fn", **p["signal"]))
            m.connect(s.y, el.f_normalized)

    def account(kind, name, p):
        if kind in ("SpringDamper", "ElastoBacklash"):
            book["springs"].append((name, p["c"], p.get("b", 0.0)))
        if kind in ("SpringDamper", "ElastoBacklash", "LossyGear", "Clutch", "Brake"):
            book["losses"].append(name)

    for k, cp in enumerate(case["couplings"]):
        name = f"cpl{k}"
        el = m.add(_element(cp["kind"], name, cp))
        signal_for(el, cp, name)
        account(cp["kind"], name, cp)
        m.connect(js[k].flange_b, el.flange_a)
        m.connect(el.flange_b, js[k + 1].flange_a)
    for k, g in enumerate(case["grounds"]):
        name = f"gnd{k}"
        el = m.add(_element(g["kind"], name, g))
        signal_for(el, g, name)
        account(g["kind"], name, g)
        if g["kind"] == "Brake":
            m.connect(js[g["at"]].flange_b, el.flange_a)
        else:
            f = m.add(Fixed(f"fix{k}"))
            m.connect(js[g["at"]].flange_b, el.flange_a)
            m.connect(el.flange_b, f.flange)
    for k, tq in enumerate(case["torques"]):
        name = f"src{k}"
        src = m.add(Torque(name, tau=tq["A"] + tq["B"] * ac.sin(2 * ac.pi * tq["f"] * ac.t)))
        m.connect(src.flange, js[tq["at"]].flange_a)
        book["sources"].append((name, "torque", f"j{tq['at']}"))
    if case["speed"] is not None:
        sp = case["speed"]
        spd = m.add(Speed("spd", w_ref=sp["w"], f_crit=sp["f_crit"]))
        m.connect(spd.flange, js[sp["at"]].flange_a)
        book["sources"].append(("spd", "speed", f"j{sp['at']}"))
    return m, book


def integral(t, y, stride=1):
    """Integral of y(t) over the run by Simpson's rule on each piece between events (the repeated output times,
    where y may jump or kink), the trapezoid rule on pieces of fewer than 3 points; with `stride` 2 on every
    other point of each piece (for the quadrature error estimate). Returns (cumulative values, final value)."""
    out = np.zeros_like(t)
    cuts = [0, *(np.nonzero(t[1:] == t[:-1])[0] + 1), len(t)]
    base = 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        idx = np.arange(a, b, stride)
        if idx[-1] != b - 1:
            idx = np.append(idx, b - 1)
        if len(idx) >= 3:
            part = cumulative_simpson(y[idx], x=t[idx], initial=0.0)
        elif len(idx) == 2:
            part = np.array([0.0, 0.5 * (y[idx[0]] + y[idx[1]]) * (t[idx[1]] - t[idx[0]])])
        else:
            part = np.zeros(1)
        out[a:b] = base + np.interp(t[a:b], t[idx], part)
        base = out[b - 1]
    return out, base


def energy_residual(res, book):
    """(max |source work - energy gained - dissipated| over time, energy turned over, smallest loss power,
    quadrature error estimate). The estimate is the change of the final residual between the output grid and
    every other point of it: the kinks of the no-pull and damping limits (continuous, so they make no events)
    cost Simpson's rule accuracy there, and that error shrinks with the grid, while a physics error would
    not."""
    t = res.t
    kin = sum(0.5 * J * res[f"{n}.w"] ** 2 for n, J in book["inertias"])
    pot = np.zeros_like(t)
    for n, c, b in book["springs"]:
        gap = np.maximum(np.abs(res[f"{n}.phi_rel"]) - b / 2, 0.0) if b > 1e-10 else np.abs(res[f"{n}.phi_rel"])
        pot = pot + 0.5 * c * gap ** 2
    loss = sum((res[f"{n}.loss_power"] for n in book["losses"]), np.zeros_like(t))
    power = np.zeros_like(t)
    for n, kind, node in book["sources"]:
        if kind == "torque":
            power = power + res[f"{n}.tau"] * res[f"{node}.w"]
        else:                                    # power into the model = -(torque into the source) * speed
            power = power - res[f"{n}.flange.tau"] * res[f"{n}.w"]
    stored = kin + pot
    (work, w_end), (dissipated, d_end) = integral(t, power), integral(t, loss)
    resid = work - (stored - stored[0]) - dissipated
    coarse = integral(t, power, 2)[1] - integral(t, loss, 2)[1] - (stored[-1] - stored[0])
    quad = abs(coarse - resid[-1])
    turnover = max(np.max(stored), np.max(np.abs(work)), np.max(np.abs(dissipated)), 1e-12)
    # the row before an event at its instant holds the old mode at the located crossing, which is reported
    # just past the crossing (acausal.simulate.crossings.past_crossing): a sliding speed of the new sign by the
    # root's tolerance (~1e-16 rad/s), so its loss power may be a round-off below 0; it is left out of the sign
    # check (the energy balance above integrates every row)
    before_event = np.append(t[1:] == t[:-1], False)
    return float(np.max(np.abs(resid))), turnover, float(np.min(loss[~before_event])), quad


#: the acausal.errors hierarchy
ACAUSAL_ERRORS = (errors.ModelError, errors.SimulationError)


def initial_speeds(case):
    """w0 of the first inertia of every group joined by rigid gears, except the group a Speed source drives
    (its speed starts at the filter's state); the gears fix the other speeds of a group."""
    groups, g = [], [0]
    for k, cp in enumerate(case["couplings"]):
        if cp["kind"] in ("IdealGear", "LossyGear"):
            g.append(k + 1)
        else:
            groups.append(g)
            g = [k + 1]
    groups.append(g)
    driven = None if case["speed"] is None else case["speed"]["at"]
    return {f"j{g[0]}.w": case["inertias"][g[0]]["w0"] for g in groups if driven not in g}


def run_case(case):
    """(outcome, detail): outcome 'simulated' or 'rejected' (an acausal error naming a component); an
    AssertionError describes a broken contract."""
    names = None
    try:
        model, book = build(case)
        names = list(model.components)
        cm = ac.compile_model(model)
        x0 = initial_speeds(case)
        res = ac.simulate(cm, T_END, x0=x0, n_points=N_OUT, **RUN)
        x = res.x
        res[res.names[-1]]                   # observed values now: a non-finite one is an error of this case
    except ACAUSAL_ERRORS as exc:
        text = str(exc)
        comp_names = names or _all_names(case)
        assert any(re.search(rf"\b{re.escape(n)}\b", text) for n in comp_names), \
            f"{type(exc).__name__} names no component: {text}"
        return "rejected", f"{type(exc).__name__}: {text}"
    assert np.all(np.isfinite(x)), "non-finite states"
    assert res.t[-1] == pytest.approx(T_END)
    short = short_pieces(res.t)
    if short:
        # a piece of fewer than 3 output points between events (two events, or the start and an event, within
        # one output interval) is integrated by the trapezoid rule, whose error on it the stride-2 estimate
        # cannot see (the same two points at either stride): found with 'zero_force_ground_clutch_energy'
        # below, where such a piece is the whole deceleration of the run (t = 0 to the stick at 4.96e-5 s <
        # 5e-5 s) and its trapezoid error, T**3 / 12 * |P''| summed over source work and loss, is 1.13e-10 J
        # (7.6e-11 + 3.8e-11 by hand), 1.2e-4 of the turnover. The run again with 4 more output points inside
        # each such piece (output points do not change the steps or events) gives every piece Simpson's rule
        # and an error estimate.
        extra = np.concatenate([np.linspace(a, b, 6)[1:-1] for a, b in short])
        again = ac.simulate(cm, T_END, x0=x0, t_eval=np.union1d(np.linspace(0.0, T_END, N_OUT), extra), **RUN)
        assert [(e.t, e.component, e.to_mode) for e in again.events] == \
            [(e.t, e.component, e.to_mode) for e in res.events], "output points changed the events"
        res = again
    return "simulated", check_energy(res, book)


def short_pieces(t):
    """(start, end) of each piece of the output between events (cut at the repeated output times, as
    `integral` cuts) that has a positive length and fewer than 3 points."""
    cuts = [0, *(np.nonzero(t[1:] == t[:-1])[0] + 1), len(t)]
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(cuts[:-1], cuts[1:]) if b - a < 3 and t[b - 1] > t[a]]


def check_energy(res, book):
    """The energy contract of a simulated case (AssertionError if broken); returns the residual as text."""
    resid, turnover, min_loss, quad = energy_residual(res, book)
    # the solver's absolute tolerance on the speeds, as energy: a model nearly at rest (w ~ 1e-5 rad/s) has an
    # energy turnover so small that atol, not rtol, bounds its error (10x: the error of the whole run)
    floor = 10 * RUN["atol"] * sum(J * float(np.max(np.abs(res[f"{n}.w"]))) for n, J in book["inertias"])
    neg_tol = 1e-9 * turnover + 1e-15           # W: round-off of a loss power in a model at (almost) rest
    assert min_loss >= -neg_tol, f"a dissipative element produced energy: {min_loss}"
    # allowed: ENERGY_TOL of the turnover plus 3x the estimated quadrature error (Simpson's rule of order 2 at
    # a kink: the error on the fine grid is about 1/3 of the fine-coarse difference)
    assert resid <= ENERGY_TOL * turnover + 3 * quad + floor, \
        f"energy balance off by {resid:.3g} of {turnover:.3g} (quadrature error estimate {quad:.3g})"
    return f"energy residual {resid / turnover:.2e} of the turnover (quadrature {quad / turnover:.1e})"


def _all_names(case):
    n = len(case["inertias"])
    out = [f"j{k}" for k in range(n)] + [f"cpl{k}" for k in range(len(case["couplings"]))]
    out += [f"gnd{k}" for k in range(len(case["grounds"]))] + [f"fix{k}" for k in range(len(case["grounds"]))]
    out += [f"cpl{k}_fn" for k in range(len(case["couplings"]))] + [f"gnd{k}_fn" for k in range(len(case["grounds"]))]
    out += [f"src{k}" for k in range(len(case["torques"]))] + ["spd"]
    return out


def _check(case, hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(case)
    if case["invalid"] is not None:
        # an invalid parameter must be reported (no silent acceptance); which component it names is checked above
        assert outcome == "rejected", f"invalid parameter {case['invalid']} accepted"
    else:
        assert outcome == "simulated", f"valid model rejected: {detail}"
    return outcome, detail


_SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow,
                                                                           HealthCheck.data_too_large],
                 database=None, print_blob=True)


N_CI = 100                       # derandomised cases in CI


def test_generated_topologies(hang_guard):
    """N_CI derandomised cases; the cases run cover every coupling and ground kind, the Speed source, chains of
    1 to 4 inertias, valid and invalid cases (checked on the cases themselves after they ran)."""
    ran = []

    @settings(max_examples=N_CI, **_SETTINGS)
    @given(case=cases())
    def one(case):
        ran.append(case)
        _check(case, hang_guard)

    one()
    assert len(ran) >= N_CI
    couplings = {c["kind"] for case in ran for c in case["couplings"]}
    grounds = {g["kind"] for case in ran for g in case["grounds"]}
    assert couplings == {"SpringDamper", "ElastoBacklash", "IdealGear", "LossyGear", "Clutch"}, couplings
    assert grounds == {"SpringDamper", "ElastoBacklash", "Clutch", "Brake"}, grounds
    assert {len(case["inertias"]) for case in ran} == {1, 2, 3, 4}
    assert any(case["speed"] is not None for case in ran) and any(case["torques"] for case in ran)
    invalid = [case for case in ran if case["invalid"] is not None]
    assert 0 < len(invalid) < len(ran)


@pytest.mark.slow
@settings(max_examples=250, **_SETTINGS)
@given(case=cases())
def test_generated_topologies_derandomised_250(case, hang_guard):
    _check(case, hang_guard)


@pytest.mark.slow
@settings(max_examples=600, **{**_SETTINGS, "derandomize": False})
@given(case=cases())
def test_generated_topologies_large(case, hang_guard):
    _check(case, hang_guard)


# -- failures found here, as minimal models ------------------------------------------------------------------
def _body_with_brake_and(other):
    """j0 (J = 0.5, at rest) held by a Brake (fn = 100 N, mu = 0.5) and by `other`, which is added too."""
    m = ac.Model("minimal")
    j = m.add(Inertia("j0", J=0.5))
    b = m.add(Brake("brake", fn_max=100.0))
    m.connect(j.flange_b, b.flange_a)
    one = m.add(Sine("fn", amplitude=0.0, offset=1.0))
    m.connect(one.y, b.f_normalized)
    return m, j, one


def test_two_stuck_friction_elements_on_one_body():
    m, j, one = _body_with_brake_and(None)
    c = m.add(Clutch("clutch", fn_max=100.0))
    f = m.add(Fixed("fix"))
    m.connect(j.flange_a, c.flange_a)
    m.connect(c.flange_b, f.flange)
    m.connect(one.y, c.f_normalized)
    src = m.add(Torque("src", tau=10.0 * ac.sin(2 * ac.pi * ac.t)))     # far below the 100 N*m capacity
    m.connect(src.flange, j.flange_a)
    res = ac.simulate(ac.compile_model(m), 0.5, x0={"j0.w": 0.0})
    assert np.all(res["j0.w"] == 0.0)                      # held: both stay stuck, the body never moves


def test_stuck_brake_against_a_speed_source():
    m, j, _ = _body_with_brake_and(None)
    spd = m.add(Speed("spd", w_ref=5.0, f_crit=20.0))
    m.connect(spd.flange, j.flange_a)
    res = ac.simulate(ac.compile_model(m), 0.5)
    assert res["j0.w"][-1] == pytest.approx(5.0, rel=1e-3)     # the filter (tau = 8 ms) reaches w_ref


#: a generated case (shrunk by hand): LossyGear between j0 and j1, j1 held near rest by a filtered Speed source
#: (w_ref ~ 0) and tied to ground by an ElastoBacklash with b = 0
LOSSY_GEAR_AGAINST_SPEED = {
    "inertias": [{"J": 0.09893473135852787, "w0": 3.8132110620352364}, {"J": 0.9, "w0": -1.9}],
    "couplings": [{"kind": "LossyGear", "ratio": 0.6,
                   "loss_table": ((0.0, 0.5144161556910115, 0.8363110386003327, 0.4169580676024439, 0.9),)}],
    "grounds": [{"at": 1, "kind": "ElastoBacklash", "c": 10.0, "d": 16.870799085482098, "b": 0.0}],
    "torques": [{"at": 0, "A": 0.0, "B": 14.003170637638142, "f": 1.9},
                {"at": 1, "A": 7.0410562514272925, "B": 0.0, "f": 17.398121864433907}],
    "speed": {"at": 1, "w": 3.3885512169004816e-31, "f_crit": 33.51614240621149}, "invalid": None}


def test_lossy_gear_against_a_speed_source_near_rest(hang_guard):
    """Was a strict xfail: at t = 0 the gear (w_a = 0) was stuck, a combination whose constraint torque is a
    division by zero (the Speed source prescribes the motion: nothing is left for s_a to determine), so the
    observed values were not finite; the event iteration flipped stuck <-> backward. Now a combination with
    non-finite guards does not solve, and the candidate its gear keeps (sliding in the direction of the
    prescribed acceleration, > 0 here) is taken: forward from the start."""
    case = LOSSY_GEAR_AGAINST_SPEED
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(case)
    assert outcome == "simulated", detail
    model, _ = build(case)
    res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
    assert res.modes["cpl0"][0] == "forward"
    assert "stuck" not in set(res.modes["cpl0"])            # never held in stuck against the prescribed motion
    assert np.all(np.isfinite(res["cpl0.s_a"])) and np.all(np.isfinite(res["spd.flange.tau"]))


def _gear_on_speed_source():
    """j0 (J = 0.5, driven by 1 N*m) -> LossyGear(ratio 2, [0, 0.8, 0.8, 0.1, 0.1]) -> Speed source
    (w_ref = 2 sin(2 pi 5 t), first-order filter f_crit = 50 Hz, starting at rest)."""
    m = ac.Model("gear_on_speed")
    j0 = m.add(Inertia("j0", J=0.5))
    g = m.add(LossyGear("g", ratio=2.0, loss_table=((0.0, 0.8, 0.8, 0.1, 0.1),)))
    spd = m.add(Speed("spd", w_ref=2.0 * ac.sin(2 * ac.pi * 5.0 * ac.t), f_crit=50.0))
    src = m.add(Torque("src", tau=1.0))
    m.connect(src.flange, j0.flange_a)
    m.connect(j0.flange_b, g.flange_a)
    m.connect(g.flange_b, spd.flange)
    return ac.compile_model(m)


def test_lossy_gear_on_a_speed_source_reverses_without_sticking():
    """Hand-derived mode sequence. The filter gives w_b(t) = A/(1 + k^2) (sin wt - k cos wt + k e^(-t/tau)),
    A = 2, w = 2 pi 5, tau = 1/(2 pi 50), k = w tau = 0.1, so w_a = 2 w_b > 0 just after t = 0 (prescribed
    acceleration > 0 at rest: forward) and changes sign where sin wt - k cos wt + k e^(-t/tau) = 0, at about
    0.1032, 0.2032, 0.3032 s. A gear whose motion is prescribed cannot stay stuck (its constraint a_a = 0
    contradicts the prescribed acceleration), so at each zero it goes straight from one direction to the
    other: forward, backward, forward, backward. In every phase the loss power is >= 0, the loss is the MSL
    quadrant value max(q1, q2) forward / min(q3, q4) backward at tau_a = 1 - J0 dw_a/dt, and the work of the
    two sources equals j0's kinetic energy gained plus the dissipation."""
    from scipy.optimize import brentq
    res = ac.simulate(_gear_on_speed_source(), 0.35, rtol=1e-9, atol=1e-12, n_points=3501)
    k, w, tau = 0.1, 2 * np.pi * 5, 1 / (2 * np.pi * 50)
    f = lambda t: np.sin(w * t) - k * np.cos(w * t) + k * np.exp(-t / tau)
    zeros = [brentq(f, z - 0.02, z + 0.02) for z in (0.1, 0.2, 0.3)]
    assert res["spd.w"] == pytest.approx(2 / (1 + k ** 2) * f(res.t), abs=1e-7)       # the filter, closed form
    ev = [(e.from_mode, e.to_mode) for e in res.events]
    assert ev == [("forward", "stuck"), ("stuck", "backward"), ("backward", "stuck"), ("stuck", "forward"),
                  ("forward", "stuck"), ("stuck", "backward")]
    assert [e.t for e in res.events][::2] == pytest.approx(zeros, abs=1e-8)
    assert res.modes["g"][0] == "forward" and "stuck" not in set(res.modes["g"])
    # the loss, from the quadrants at the torque j0 needs
    tau_a = 1.0 - 0.5 * res["j0.a"]
    q1, q2 = 0.2 * tau_a + 0.1, (1 - 1 / 0.8) * tau_a + 0.1
    q3, q4 = 0.2 * tau_a - 0.1, (1 - 1 / 0.8) * tau_a - 0.1
    fwd, bwd = res.modes["g"] == "forward", res.modes["g"] == "backward"
    assert res["g.tau_loss"][fwd] == pytest.approx(np.maximum(q1, q2)[fwd], abs=1e-9)
    assert res["g.tau_loss"][bwd] == pytest.approx(np.minimum(q3, q4)[bwd], abs=1e-9)
    assert np.min(res["g.loss_power"]) >= -1e-12
    power = 1.0 * res["j0.w"] - res["spd.flange.tau"] * res["spd.w"]
    (work, _), (lost, _) = integral(res.t, power), integral(res.t, res["g.loss_power"])
    kin = 0.25 * res["j0.w"] ** 2
    assert np.max(np.abs(work - (kin - kin[0]) - lost)) <= 1e-6 * np.max(np.abs(work))


def _coasting_gear(J1, table, ratio=1.0):
    case = {"inertias": [{"J": 1.0, "w0": 1.0}, {"J": J1, "w0": 0.0}],
            "couplings": [{"kind": "LossyGear", "ratio": ratio, "loss_table": table}],
            "grounds": [], "torques": [], "speed": None, "invalid": None}
    model, book = build(case)
    res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
    return res, book


@pytest.mark.parametrize("J1, bf2, ratio", [(1.0, 1.0, 1.0), (3.0, 2.0, 1.0), (0.5, 0.2, 2.0)])
def test_lossy_gear_unit_efficiency_unequal_bearing_friction(J1, bf2, ratio):
    """Two inertias (J0 = 1 at w_a = 1 rad/s, J1) coasting through LossyGear(ratio, [0, 1, 1, 0.5, bf2]).

    Found by the generated topologies: flange_b's inertia got no torque (the compiler's linear-loop constant
    term evaluated the driving-side relation at tau = 0; tests/core/test_relations_in_loops.py). Hand-derived
    with the unit-efficiency rule (LossyGear docstring: the eta -> 1 limit of the MSL loss): neither side's
    efficiency matters, the loss referred to flange_a is L = max(0.5, bf2); the body referred to flange_a has
    J0 + J1/ratio^2, so dw_a/dt = -L/(J0 + J1/ratio^2), and j0 alone gives tau_a = -J0 dw_a/dt. (1, 1, 1):
    the MSL's own switch tau_a >= tau_bf1/2 would keep L = 0.5; (3, 2, 1) is a case where that switch has no
    consistent value (L = 0.5 gives tau_a = 0.125 < 0.25, L = 2 gives 0.5 > 0.25)."""
    table = ((0.0, 1.0, 1.0, 0.5, bf2),)
    res, book = _coasting_gear(J1, table, ratio)
    L = max(0.5, bf2)
    a = -L / (1.0 + J1 / ratio ** 2)
    assert res["j0.a"] == pytest.approx(np.full(N_OUT, a), rel=1e-12)
    assert res["cpl0.tau_loss"] == pytest.approx(np.full(N_OUT, L), rel=1e-12)
    assert res["cpl0.flange_a.tau"] == pytest.approx(np.full(N_OUT, -a), rel=1e-12)
    # Newton's law on flange_b's inertia: J1 dw1/dt = -(torque j1 puts into the gear) = -flange_b.tau
    assert J1 * res["j1.a"] == pytest.approx(-res["cpl0.flange_b.tau"], rel=1e-12)
    assert res.final("j1.w") == pytest.approx((1.0 + a * T_END) / ratio, rel=1e-10)
    resid, turnover, min_loss, quad = energy_residual(res, book)
    assert min_loss > 0 and resid <= 1e-9 * turnover
    # the limit: the general (MSL) formulas with the efficiencies a hair below 1 give the same motion
    near, _ = _coasting_gear(J1, ((0.0, 1 - 1e-9, 1 - 1e-9, 0.5, bf2),), ratio)
    assert near["j0.a"] == pytest.approx(res["j0.a"], rel=1e-6)


@pytest.mark.parametrize("amplitude", [0.5, 0.001953125, 1e-6, 1e-9, 1e-12])
def test_small_normal_force_zero_crossing_is_found(amplitude):
    """Inertia J = 1 at w0 = 2 rad/s, Clutch (fn_max = 1 N) to ground, f_normalized = amplitude sin(2 pi 11 t).
    Hand-derived from the friction state machine (free = fn <= 0): it slides backward (w_rel = -2 rad/s) while
    fn > 0, goes free when fn falls to 0 at t = 1/22 s and engages again when fn rises at 2/22 s, whatever
    the amplitude. Was a strict xfail at 1.95e-3: the states barely move under a 2 mN normal force, so the
    solver's steps grew beyond the half period and the guard -fn had the same sign at both ends of a step;
    the clutch slid on with fn < 0 and produced energy (guards are now also sampled inside each step). At
    1e-12 (the generator's smallest amplitude) the falling crossing was taken for round-off: the clutch had
    just engaged and -fn never left the round-off band of its component, 1e-12 of the slip speed of 2 rad/s
    (events.HybridRunner._spurious_crossing); a guard that the states do not move is now never round-off."""
    m = ac.Model("small_fn")
    j = m.add(Inertia("j", J=1.0))
    c = m.add(Clutch("c", fn_max=1.0))
    f = m.add(Fixed("f"))
    s = m.add(Sine("s", amplitude=amplitude, f=11.0))
    m.connect(j.flange_b, c.flange_a)
    m.connect(c.flange_b, f.flange)
    m.connect(s.y, c.f_normalized)
    cm = ac.compile_model(m)
    res = ac.simulate(cm, 0.1, x0={"j.w": 2.0}, rtol=1e-7, atol=1e-9, n_points=201)   # the failing setting
    assert [e.t for e in res.events if e.to_mode == "free"] == pytest.approx([1 / 22], abs=1e-12)
    assert [e.t for e in res.events if e.from_mode == "free"][-1] == pytest.approx(2 / 22, abs=1e-12)
    free = res.modes["c"] == "free"
    assert np.all(free[(res.t > 1 / 22 + 1e-9) & (res.t < 2 / 22 - 1e-9)])
    assert not np.any(free[(res.t > 1e-9) & (res.t < 1 / 22 - 1e-9)])
    assert np.min(res["c.loss_power"]) >= -1e-12 * amplitude
    # sliding backward at w_rel = -w: j decelerates by the friction torque 0.5 * fn (mu = 0.5), exactly
    t1 = 1 / 22
    dw = 0.5 * amplitude * (1 - np.cos(2 * np.pi * 11 * t1)) / (2 * np.pi * 11)
    res = ac.simulate(cm, 0.1, x0={"j.w": 2.0}, rtol=1e-10, atol=1e-12, n_points=201)
    k = int(np.argmin(np.abs(res.t - t1)))
    assert 2.0 - res["j.w"][k] == pytest.approx(dw, rel=1e-6, abs=1e-10)


SIMULTANEOUS_BREAKAWAY = {
    "inertias": [{"J": 1.0, "w0": 0.0}, {"J": 1.0, "w0": 0.0}, {"J": 0.25, "w0": 0.0}, {"J": 0.3125, "w0": 5.0}],
    "couplings": [{"kind": "SpringDamper", "c": 10.0, "d": 0.0},
                  {"kind": "Clutch", "fn_max": 50.0, "mu_pos": ((0.0, 0.5), (50.0, 0.5)),
                   "signal": {"amplitude": 0.25, "f": 1.0, "phase": 0.0, "offset": 0.0}},
                  {"kind": "Clutch", "fn_max": 1.0, "mu_pos": ((0.0, 0.25), (50.0, 0.25)),
                   "signal": {"amplitude": 1.0, "f": 1.0, "phase": 0.0, "offset": 0.7944126281138743}}],
    "grounds": [{"at": 1, "kind": "SpringDamper", "c": 10.0, "d": 0.0},
                {"at": 3, "kind": "SpringDamper", "c": 76.0, "d": 0.0}],
    "torques": [], "speed": None, "invalid": None}


def test_simultaneous_breakaway_does_not_slide_against_its_speed(hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(SIMULTANEOUS_BREAKAWAY)
    assert outcome == "simulated", detail


#: generated cases that failed (valid models rejected or energy off) and what was wrong; each now simulates
#: with the energy balance and non-negative loss powers (run_case)
REGRESSIONS = {
    # Found by the slow random run (session 13), and rejected the same way by session 12's code: a speed source
    # winds a spring to j1, held to ground by a clutch and geared (LossyGear, ratio 2) to j2, held by another;
    # the gear breaks away at t = 0.0503 s. The run itself was fine (three breakaways), but the observed values
    # were not: each point's Newton block (the three friction elements' path parameters, rank-deficient while
    # all stick) started from the run's last solution, and at the breakaway point that start led to a
    # contradicting residual of 0.333 ("Inconsistent algebraic loop"). Each point now starts from the one
    # before it, as along the integration (`RhsEvaluator.work_matrix`).
    'stuck_lossy_gear_between_two_clutches': {
        'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0},
                      {'kind': 'LossyGear', 'ratio': 2.0, 'loss_table': ((0.0, 0.5, 0.5, 0.0, 0.5),)}],
        'grounds': [{'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}},
                    {'at': 2, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
        'torques': [], 'speed': {'at': 0, 'w': 2.0, 'f_crit': 5.0}, 'invalid': None},
    # Found by the slow random run of session 14 (seed 8, shrunk): a lossy gear between j1 and j2, both held to
    # ground by clutches, slides backward at rest at its limit after t = 0.0992 s. The run was fine, but the
    # observed value at the event point was not: its Newton block (the three path parameters, rank-deficient)
    # started from the modes before the event, converged on the branch tau_loss = 0 of the gear's loss
    # min(0, -tau_a), and its minimum-norm projection crossed the kink to the other branch, where it did not
    # solve (residual 0.054, "Inconsistent algebraic loop"). When the projection does not solve, the block
    # now takes minimum-norm Gauss-Newton steps to the minimum-norm solution on the branch it lands on
    # (`NewtonStage._minimum_norm`): the integration's own solution there.
    'lossy_gear_at_rest_between_two_clutches': {
        'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 1.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 1.0},
                      {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)},
                      {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}],
        'grounds': [{'at': 1, 'kind': 'Clutch', 'fn_max': 19.0, 'mu_pos': ((0.0, 0.5625), (50.0, 0.5625)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}},
                    {'at': 2, 'kind': 'Clutch', 'fn_max': 14.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
        'torques': [], 'speed': None, 'invalid': None},
    # Found by the slow random run of session 14 (seed 5, shrunk): a spring, then two lossy gears of ratio 1, a
    # clutch holding j1, torque sin(2 pi t) on j0. Everything stays at rest (the clutch and the stuck gear cpl2
    # hold the load; cpl1 slides at rest at its limit from t = 0), but inside the first segment the Newton
    # block's minimum-norm projection crossed the kink of cpl1's loss min(0, -tau_a) at tau_a = 0 ("Inconsistent
    # algebraic loop ... at t = 0.0061 s", residual 1.2e-6) and the run stopped: the loop had a solution all
    # along. Fixed with the case above.
    'two_lossy_gears_held_by_one_clutch': {
        'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0},
                      {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)},
                      {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 1.0, 0.0, 1.0),)}],
        'grounds': [{'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
        'torques': [{'at': 0, 'A': 0.0, 'B': 1.0, 'f': 1.0}], 'speed': None, 'invalid': None},
    # the 'LossyGear energy balance' case: a backlash contact began and ended inside one RK45 step, so the spring
    # energy appeared without work
    'missed_backlash_contact': {'inertias': [{'J': 0.010000000000000002, 'w0': -1.1},
                      {'J': 0.08801956316957986, 'w0': 16.64826117189805},
                      {'J': 0.8093704399860835, 'w0': -1.531394222589254e-253},
                      {'J': 0.8115945430367204, 'w0': -3.989583919035524e-34}],
         'couplings': [{'kind': 'LossyGear',
                        'ratio': 2.00001,
                        'loss_table': ((0.0, 0.5, 0.6207443505636241, 0.11293456602058652, 1.7177558023761907),)},
                       {'kind': 'ElastoBacklash',
                        'c': 957.4145243822757,
                        'd': 10.642044484118697,
                        'b': 0.012194986146342932},
                       {'kind': 'LossyGear',
                        'ratio': 0.25,
                        'loss_table': ((0.0, 0.5, 0.5, 1.1839634027310315, 0.5057551048758532),)}],
         'grounds': [],
         'torques': [],
         'speed': None,
         'invalid': None},
    # a Clutch and a LossyGear stuck at t = 0 on a body a Speed source drives: every one-element change failed
    # (Inconsistent algebraic loop)
    'friction_elements_on_a_speed_source': {'inertias': [{'J': 0.8708384630226276, 'w0': 19.147962608796625},
                      {'J': 0.99999, 'w0': 4.7398586140538015}],
         'couplings': [{'kind': 'LossyGear',
                        'ratio': 2.6710774877981223,
                        'loss_table': ((0.0,
                                        0.9493851635507166,
                                        0.99999,
                                        0.03508094072058164,
                                        0.7124046585015461),)}],
         'grounds': [{'at': 0,
                      'kind': 'Clutch',
                      'fn_max': 77.46337596816915,
                      'mu_pos': ((0.0, 0.2618156279407396), (50.0, 0.2820009863423166)),
                      'signal': {'amplitude': 4.783615667359162e-17,
                                 'f': 0.5000000000000001,
                                 'phase': 2.8305151275348727e-207,
                                 'offset': 0.6}},
                     {'at': 1,
                      'kind': 'ElastoBacklash',
                      'c': 4106.145679506806,
                      'd': 1.4156455132685377,
                      'b': 0.07976944832434377}],
         'torques': [{'at': 0, 'A': 7.15720249973257, 'B': 18.606251232243572, 'f': 14.001978647144622},
                     {'at': 0, 'A': -4.403767083494007, 'B': 1e-09, 'f': 0.5000000000000001}],
         'speed': {'at': 0, 'w': -17.562593575698855, 'f_crit': 20.23166316794748},
         'invalid': None},
    # both normal forces rise at one instant; located a round-off before the crossing, the clutches flipped free <->
    # backward in turn
    'two_clutches_on_one_normal_force': {'inertias': [{'J': 0.49626906736355386, 'w0': 13.66759484786165},
                      {'J': 0.12747289880750767, 'w0': 1e-13},
                      {'J': 0.6598672222132864, 'w0': -1.0406609182065928e-171},
                      {'J': 0.5, 'w0': -2.138423682923097}],
         'couplings': [{'kind': 'Clutch',
                        'fn_max': 180.31408399731419,
                        'mu_pos': ((0.0, 0.1), (50.0, 0.11000000000000001)),
                        'signal': {'amplitude': 0.26844772765434716,
                                   'f': 2.2584666516329546,
                                   'phase': 6.2,
                                   'offset': -5.960464477539063e-08}},
                       {'kind': 'ElastoBacklash',
                        'c': 5573.399794814695,
                        'd': 7.9032821021214765,
                        'b': 0.0642482080585697},
                       {'kind': 'Clutch',
                        'fn_max': 180.31408399731419,
                        'mu_pos': ((0.0, 0.1), (50.0, 0.11000000000000001)),
                        'signal': {'amplitude': 0.26844772765434716,
                                   'f': 2.2584666516329546,
                                   'phase': 6.2,
                                   'offset': -5.960464477539063e-08}}],
         'grounds': [],
         'torques': [],
         'speed': None,
         'invalid': None},
    # Found by the slow random run of session 14 (test_generated_topologies_large, seed 1, shrunk), and rejected
    # by session 13's code (9504168): j0 and j1 at rest, each held to ground by a clutch whose normal force
    # sin(2 pi t) rises from exactly 0 at t = 0. The two rising guards cross at the same instant and are
    # reported one per event instant: gnd0 engaged (stuck) at the first, and at the second, where gnd1's guard
    # fired, gnd0 decided on its values alone (fn = 0: free), so gnd0 and gnd1 took turns, free <-> stuck, 51
    # events at t = 0: ChatteringError. A component is now told which of its guards have fired at this time
    # (ModeValues.fired_at_t), and an engaged friction element whose normal force rose from 0 at this time
    # stays engaged at fn = 0 (PartialFriction.decide): both stick at t = 0, gnd1 breaks away at 1.5e-13 s.
    'two_ground_clutches_engaging_from_zero_force': {
        'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 1.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}, {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}],
        'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}},
                    {'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}}],
        'torques': [], 'speed': None, 'invalid': None},
    # the same two clutches on one body (j1): at the zero capacity of t = 0 the pair breaks away at once, which
    # sent each clutch free at its breakaway (fn = 0) and chattered the same way
    'two_clutches_on_one_body_engaging_from_zero_force': {
        'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 1.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}, {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}],
        'grounds': [{'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}},
                    {'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}}],
        'torques': [], 'speed': None, 'invalid': None},
    # Found by the slow random run of session 14 (seed 6, shrunk), and failed by session 13's code (9504168):
    # j0 at 1/32 rad/s on a ground clutch (fn_max = 32 N) with f_normalized = 1e-12 sin(16 pi t). The clutch
    # engages as fn rises from 0 at t = 0; the crossing where fn falls to 0 again (0.0625 s) was taken for
    # round-off (events.HybridRunner._spurious_crossing: the clutch had just changed mode and -fn never left
    # the band 1e-12 * fn_scale = 3.2e-11 N, the size of fn itself), so it slid on backward with fn < 0 for
    # 750 rows: loss power -5.0e-13 W against the allowance -4.9e-13 W. The band now leaves out parameter
    # probes (fn_scale), and a guard that the states do not move (fn from a signal) is never round-off.
    'tiny_normal_force_falls_after_engaging': {
        'inertias': [{'J': 1.0, 'w0': 0.03125}],
        'couplings': [],
        'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 32.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1e-12, 'f': 8.0, 'phase': 0.0, 'offset': 0.0}}],
        'torques': [], 'speed': None, 'invalid': None},
    # a LossyGear and a Clutch stuck on one body with no split of the holding torque inside both capacities: the
    # iteration flipped one element at a time
    'gear_and_clutch_without_a_stuck_split': {'inertias': [{'J': 0.17296496750280718, 'w0': -8.734659058926501e-279},
                      {'J': 0.6276520538025281, 'w0': -3.4579909869552226e-234}],
         'couplings': [{'kind': 'LossyGear',
                        'ratio': 1.9119668690703258,
                        'loss_table': ((0.0,
                                        0.99999,
                                        0.5110713608784802,
                                        1.0043526519776578,
                                        0.016818303818917805),)}],
         'grounds': [{'at': 0, 'kind': 'SpringDamper', 'c': 6874.325781714882, 'd': 2.4},
                     {'at': 1,
                      'kind': 'Clutch',
                      'fn_max': 197.617138198039,
                      'mu_pos': ((0.0, 0.5), (50.0, 0.5368337771974343)),
                      'signal': {'amplitude': 0.001,
                                 'f': 18.32503944841756,
                                 'phase': 6.279999999999999,
                                 'offset': 0.6140295652979595}}],
         'torques': [{'at': 0, 'A': -19.00104134445229, 'B': 4.850061727344413, 'f': 0.9669820794673541},
                     {'at': 0, 'A': 1.4637202826693283, 'B': 13.620212562463118, 'f': 1.037304971038052}],
         'speed': None,
         'invalid': None},
    # two LossyGears in a chain at rest, sliding at their limits on the switching surface of the driving-side
    # relation eta_pos: it flipped at every step (55 events within 1e-9 s); the loss is now max(q1, q2) / min(q3,
    # q4), no relation
    'two_lossy_gears_on_the_driving_side_switch': {'inertias': [{'J': 0.40732360618019414, 'w0': 4.2967931407582824},
                      {'J': 0.1625520572083606, 'w0': -5.629147929524421e-274},
                      {'J': 0.7710981442691985, 'w0': 5.357255529225892},
                      {'J': 0.402049304700786, 'w0': 7.232632030260845}],
         'couplings': [{'kind': 'LossyGear',
                        'ratio': 2.983643868608624,
                        'loss_table': ((0.0,
                                        0.5039888775034428,
                                        0.9785625639022265,
                                        1.6084742421191511,
                                        1.70624970499246),)},
                       {'kind': 'LossyGear',
                        'ratio': 2.20689849535868,
                        'loss_table': ((0.0,
                                        0.6263169457440304,
                                        0.9165146778898607,
                                        2.225073858507e-311,
                                        1.5305493337589624),)},
                       {'kind': 'ElastoBacklash', 'c': 4190.988124443196, 'd': 16.20090864810411, 'b': 0.0}],
         'grounds': [{'at': 0, 'kind': 'SpringDamper', 'c': 100.0, 'd': 1.0},
                     {'at': 1,
                      'kind': 'Clutch',
                      'fn_max': 194.5229712571741,
                      'mu_pos': ((0.0, 0.5136776783483867), (50.0, 0.616413214018064)),
                      'signal': {'amplitude': 0.7323598605649281,
                                 'f': 1.9,
                                 'phase': 0.7996037697824151,
                                 'offset': 0.29949727538104104}},
                     {'at': 2,
                      'kind': 'Clutch',
                      'fn_max': 1.5,
                      'mu_pos': ((0.0, 0.1), (50.0, 0.11499999999999999)),
                      'signal': {'amplitude': 0.6735126248906816,
                                 'f': 10.419770800490506,
                                 'phase': 1.0533594851825268,
                                 'offset': -0.0641793999089045}},
                     {'at': 3, 'kind': 'SpringDamper', 'c': 8937.24300876506, 'd': 1.0085879662389196e-267}],
         'torques': [{'at': 2, 'A': -1.5349791105770685e-199, 'B': 2.00001, 'f': 19.637305469279728}],
         'speed': None,
         'invalid': None},
}


# Found by the CI-size run in another test order (session 7): a speed source winds two springs (c = 10, no
# damping) towards a LossyGear (eta_mf1 = 1, eta_mf2 = 0.5, no bearing friction) that starts at rest. Its torque
# at t = 1e-8 s is ~1e-38 N m, so it breaks away at once, and its speed is j0's speed minus the two springs'
# relative speeds (the states): ~3e-7 rad/s minus ~3e-7 rad/s, a round-off of 1e-22 whose sign is noise. Its
# guard "w falls to 0" crossed that noise: stuck -> forward -> stuck ... at one instant, ChatteringError. A
# crossing of a guard that has not left the round-off band of its component since the component changed mode
# is now no event (events.HybridRunner._spurious_crossing): the gear slides forward from the start, once.
GEAR_AT_ROUND_OFF_SPEED = {
    'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 0.5, 'w0': 0.0}, {'J': 0.5, 'w0': 0.0}],
    'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}, {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0},
                  {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)}],
    'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                 'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}}],
    'torques': [], 'speed': {'at': 0, 'w': 1.0, 'f_crit': 5.0}, 'invalid': None}


def test_gear_at_round_off_speed_slides_once(hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(GEAR_AT_ROUND_OFF_SPEED)
    assert outcome == "simulated", detail
    model, _ = build(GEAR_AT_ROUND_OFF_SPEED)
    res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(GEAR_AT_ROUND_OFF_SPEED), n_points=N_OUT,
                      **RUN)
    gear = [(e.from_mode, e.to_mode) for e in res.events if e.component == "cpl2"]
    assert gear == [("stuck", "forward")] and res.events[0].t < 1e-5      # at once: its torque is ~0
    # forward with eta_mf1 = 1 and a driving torque >= 0 the gear is lossless: j2 and j3 (ratio 1) are one body
    # of J = 1, wound by j0's prescribed angle phi0 = t - tau (1 - exp(-t / tau)) (the speed filter, first order,
    # tau = 1 / (2 pi f_crit)) through two springs c = 10 and j1 (J = 1): the linear system by hand, scipy
    from scipy.integrate import solve_ivp
    tau, c = 1.0 / (2 * np.pi * 5.0), 10.0

    def f(t, y):
        phi0 = t - tau * (1.0 - np.exp(-t / tau))
        p1, w1, p2, w2 = y
        return [w1, c * (phi0 - p1) - c * (p1 - p2), w2, c * (p1 - p2)]
    ref = solve_ivp(f, (0.0, T_END), [0.0] * 4, dense_output=True, rtol=1e-12, atol=1e-16, method="DOP853")
    y = ref.sol(res.t)
    assert np.all(c * (y[0] - y[2]) >= 0.0)                       # the gear's driving torque: never pulling
    assert res["j3.w"] == pytest.approx(y[3], rel=1e-5, abs=1e-6 * np.max(y[3]))
    assert res["j2.w"] == pytest.approx(res["j3.w"]) and res["j3.w"][-1] > 1e-4


@pytest.mark.parametrize("name", sorted(REGRESSIONS))
def test_generated_regression(name, hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(REGRESSIONS[name])
    assert outcome == "simulated", detail


# Found by the slow random runs of session 14 and not fixed yet: each is rejected with an inconsistent loop,
# though the model is sound. Strict: a fix makes the test pass and it then fails, to be moved to REGRESSIONS.
KNOWN_OPEN = {
    # seed 4: a clutch on a body driven by a filtered Speed source at 1.95e-13 rad/s engages when its normal
    # force rises (t = 0.0408 s). The slip speed, about 1e-11 rad/s, counts as 0 (the friction law's rounding
    # 1e-10), so the clutch sticks against the prescribed motion; the contradiction (8.4e-10 rad/s^2, all of that
    # equation) is below the Newton block's acceptance 1e-8 (1 + |J||z|), absolute here, and grows during the
    # stuck segment until it is raised inside a step (1.1e-8 at t = 0.1 s), where no mode search runs. The
    # right mode is sliding backward (the prescribed speed's sign), which the friction law does not choose at
    # |w| below its rounding.
    'clutch_against_a_round_off_speed_source': {
        'inertias': [{'J': 1.0, 'w0': 0.0}], 'couplings': [],
        'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 1.0, 'f': 5.0, 'phase': 5.0, 'offset': 0.0}}],
        'torques': [], 'speed': {'at': 0, 'w': 1.9522098617200597e-13, 'f_crit': 13.0}, 'invalid': None},
    # seed 5: a brake at j1 and two lossy gears (ratio 1, efficiencies 1 and 0.5) to j3, which a filtered Speed
    # source accelerates from rest (-31.4 rad/s^2 at t = 0). The start modes (all stuck) contradict the source
    # (residual 31.4); every candidate with a stuck gear gives non-finite guards of the gears, and the
    # mixed-system search ends on stuck gears with the brake stuck ("Inconsistent algebraic loop for gnd0.s_a
    # at t = 0"). Sliding gears or a sliding brake would carry the prescribed motion.
    'brake_behind_two_lossy_gears_on_a_speed_source': {
        'inertias': [{'J': 1.0, 'w0': 0.0}] * 4,
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0},
                      {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)},
                      {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)}],
        'grounds': [{'at': 1, 'kind': 'Brake', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
        'torques': [], 'speed': {'at': 3, 'w': -1.0, 'f_crit': 5.0}, 'invalid': None},
}


@pytest.mark.xfail(strict=True, reason="known open: rejected as an inconsistent loop (KNOWN_OPEN)")
@pytest.mark.parametrize("name", sorted(KNOWN_OPEN))
def test_known_open_case(name, hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(KNOWN_OPEN[name])
    assert outcome == "simulated", detail


def test_clutches_engaging_from_zero_force_modes(hang_guard):
    """'two_ground_clutches_engaging_from_zero_force': both clutches stick at t = 0 (the bodies are at rest);
    gnd0 holds j0 (no load reaches it until the springs wind up), gnd1 breaks away at once (the spring to j2
    pulls j1 with 10 t N*m against a capacity of 0.5 sin(2 pi t) ~ pi t N*m) and slides backward (w_rel = -j1.w)
    from then on; neither is free while its normal force is above 0 (0 < t < 0.1 s)."""
    case = REGRESSIONS["two_ground_clutches_engaging_from_zero_force"]
    with hang_guard(CASE_TIMEOUT):
        model, _ = build(case)
        res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
    ev = [(e.component, e.from_mode, e.to_mode) for e in res.events]
    assert ev[:2] == [("gnd0", "free", "stuck"), ("gnd1", "free", "stuck")]
    assert all(e.t == 0.0 for e in res.events[:2])
    assert ("gnd1", "stuck", "backward") in ev and res.events[2].t < 1e-9
    after = res.t > 1e-9
    assert "free" not in set(res.modes["gnd0"][after]) | set(res.modes["gnd1"][after])
    assert np.all(res.modes["gnd1"][res.t > 1e-6] == "backward")


def _released_clutch(f_normalized):
    """j (J = 1, w0 = 2 rad/s) on a ground Clutch (fn_max = 1 N, mu = 0.5) whose f_normalized is the block
    given (added and connected)."""
    m = ac.Model("released")
    j = m.add(Inertia("j", J=1.0))
    c = m.add(Clutch("c", fn_max=1.0))
    f = m.add(Fixed("f"))
    m.connect(j.flange_b, c.flange_a)
    m.connect(c.flange_b, f.flange)
    m.add(f_normalized)
    m.connect(f_normalized.y, c.f_normalized)
    return ac.simulate(ac.compile_model(m), 0.1, x0={"j.w": 2.0}, rtol=1e-7, atol=1e-9, n_points=201)


@pytest.mark.parametrize("how", ["ramp to 0", "falls through 0"])
def test_released_clutch_goes_free_and_stays_free(how):
    """A normal force that falls to 0 frees the clutch, also with the rule that keeps an engaged clutch whose
    normal force rose from 0 at the instant (PartialFriction.decide), and a normal force that stays 0 does not
    engage it again. Ramp: f_normalized = 1 - t / 0.05 until 0.05 s, then exactly 0 (the time event at the
    ramp's end frees it). Sine: f_normalized = sin(2 pi 10 t), rising from exactly 0 at t = 0 (engages then),
    falls through 0 at 0.05 s (free) and rises at 0.1 s, the end."""
    from acausal.library.blocks import Ramp
    if how == "ramp to 0":
        res = _released_clutch(Ramp("fn", height=-1.0, duration=0.05, offset=1.0))
    else:
        res = _released_clutch(Sine("fn", amplitude=1.0, f=10.0))
    free = [e.t for e in res.events if e.to_mode == "free"]
    assert free == pytest.approx([0.05], abs=1e-12)
    assert not [e for e in res.events if e.from_mode == "free" and e.t > 0.0]       # never engages again
    assert np.all(res.modes["c"][res.t > 0.05 + 1e-9] == "free")
    assert "free" not in set(res.modes["c"][(res.t > 0.0) & (res.t < 0.05)])
    assert np.min(res["c.loss_power"]) >= -1e-15


# Found by the slow derandomised run (session 5), and rejected by the code of session 4 too: two clutches
# holding two geared inertias to ground (a rank-deficient stuck pair, split by minimum norm) while a spring
# loads them. When gnd0's minimum-norm share reaches its capacity (t = 0.0629 s) it breaks away, but gnd1 still
# holds the gear, so gnd0 slides at zero speed at its limit; its stick guard used to fire on the dense output's
# round-off (1e-20 rad/s), and it stuck again at once: ChatteringError. A mode guard of a component that just
# changed mode, exactly at 0 and still there over the next instant, is now measured from a round-off above 0
# (events.HybridRunner._guard_functions),
# so gnd0 slides at its limit until the pair's capacity is reached and gnd1 breaks away too (t = 0.0757 s;
# both instants against the closed form in tests/core/test_held_at_rest.py).
REDUNDANT_STUCK_PAIR = {
    'inertias': [{'J': 1.0, 'w0': 1.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
    'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}, {'kind': 'IdealGear', 'ratio': -2.0}],
    'grounds': [{'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                 'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}},
                {'at': 2, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                 'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
    'torques': [], 'speed': None, 'invalid': None}


def test_redundant_stuck_pair_breaks_away_together(hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(REDUNDANT_STUCK_PAIR)
    assert outcome == "simulated", detail


# Found by the slow random run of session 10 (`-m slow`, test_generated_topologies_large), and rejected by the
# code of session 9 (commit 5e29a7f) the same way: two lossy gears of ratio 1 between three bodies, the third
# held to ground by a clutch whose normal force is 9.9e-116 N (the generated signal's offset), the fourth body
# joined by a spring. The stuck gears hold the three bodies at rest; the clutch (capacity 5e-116 N*m) slides
# backward at their round-off speed (4e-35 rad/s). At t = 0.0139 s that speed crossed 0: the clutch stuck,
# took its minimum-norm share of the stuck group (-0.187 N*m, beyond its capacity), broke away backward again,
# its speed re-initialised to exactly 0, all at one instant, so its mode did not change over the instant. The
# round-off band rules for a guard of a component that has just changed mode (events.HybridRunner:
# _spurious_crossing, _guard_functions) looked only at the net change, so in the next segment the speed's
# round-off (accelerations of +-1e-31 rad/s**2) crossed 0 again at once: stuck -> backward 52 times within
# 1e-9 s, ChatteringError. The same with a capacity of 1e-30 (at t = 0.0139 s) or 1e-25 N*m (at 9.5e-4 s): not
# a matter of the capacity's size. A component that changed mode and came back in one event iteration now
# counts as changed for the next segment: the clutch slides through, at ~0 speed with its ~0 torque, and the
# run equals the same model without the clutch (test below).
NEAR_ZERO_CAPACITY_BETWEEN_LOSSY_GEARS = {
    'inertias': [{'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.5}],
    'couplings': [{'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 0.5, 1.0, 0.0, 1.0),)},
                  {'kind': 'LossyGear', 'ratio': 1.0, 'loss_table': ((0.0, 1.0, 0.5, 0.0, 0.0),)},
                  {'kind': 'SpringDamper', 'c': 10.0, 'd': 1.0}],
    'grounds': [{'at': 2, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                 'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 9.92609760343767e-116}}],
    'torques': [], 'speed': None, 'invalid': None}


# Two more found by the same run, failing the same way on session 9's code (5e29a7f, same numbers), both with a
# ground clutch of zero normal force next to a spring on a slowly turning body (w0 = 2**-9 rad/s):
# 'zero_force_ground_clutch_negative_loss': the loss power of cpl0 (a coupling clutch, stuck from t = 7.1e-5 s)
# was -5.4e-15 W against the round-off allowance of -2.0e-15 W. Its slip speed w_rel = j1.w - j0.w is not a
# state; the stick re-initialises it to 0 by a Gauss-Newton step on the states (events.HybridRunner._reinit),
# which accepted |w_rel| <= 1e-13 rad/s absolute and so left the 5.7e-15 rad/s of the located crossing: the
# stuck clutch crept at that speed under its constraint torque of -0.95 N*m, tau * w_rel = -5.4e-15 W, energy
# from friction (a modelling error, not round-off: the speeds are 6e-4 rad/s, their round-off 1e-19). The
# re-initialisation now ends at the states' round-off: w_rel is 1e-19 after the stick, the loss power -2e-19 W.
# 'zero_force_ground_clutch_energy': the energy balance was off by 1.13e-10 J of a 9.5e-7 J turnover against
# the 1.05e-10 J allowed. The model is right (with 200001 output points the residual is 7e-21 J): j0 stops at
# 4.96e-5 s, before the first output point after t = 0, so the whole deceleration was one piece of two points,
# integrated by the trapezoid rule, whose error (1.13e-10 J, derived by hand in the test
# test_trapezoid_error_of_a_two_point_piece) the stride-2 error estimate cannot see. run_case now samples such
# pieces with more output points; the allowances are unchanged (test_energy_check_catches_real_errors).
ROUNDOFF_ENERGY_CASES = {
    'zero_force_ground_clutch_negative_loss': {
        'inertias': [{'J': 0.5, 'w0': 0.001953125}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
        'couplings': [{'kind': 'Clutch', 'fn_max': 19.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                       'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}},
                      {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}],
        'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}},
                    {'at': 1, 'kind': 'Clutch', 'fn_max': 2.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 1.0}}],
        'torques': [{'at': 0, 'A': 0.0, 'B': 1.0, 'f': 2.0}], 'speed': None, 'invalid': None},
    'zero_force_ground_clutch_energy': {
        'inertias': [{'J': 0.5, 'w0': 0.001953125}, {'J': 1.0, 'w0': 0.0}, {'J': 1.0, 'w0': 0.0}],
        'couplings': [{'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}, {'kind': 'SpringDamper', 'c': 10.0, 'd': 0.0}],
        'grounds': [{'at': 0, 'kind': 'Clutch', 'fn_max': 70.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.5625}},
                    {'at': 1, 'kind': 'Clutch', 'fn_max': 1.0, 'mu_pos': ((0.0, 0.5), (50.0, 0.5)),
                     'signal': {'amplitude': 0.0, 'f': 1.0, 'phase': 0.0, 'offset': 0.0}}],
        'torques': [{'at': 0, 'A': 0.0, 'B': 3.0, 'f': 5.0}], 'speed': None, 'invalid': None},
}




def _capacity_case(offset):
    case = {**NEAR_ZERO_CAPACITY_BETWEEN_LOSSY_GEARS}
    gnd = {**case["grounds"][0], "signal": {**case["grounds"][0]["signal"], "offset": offset}}
    return {**case, "grounds": [gnd]}


@pytest.mark.parametrize("offset", [9.92609760343767e-116, 1e-30, 1e-25, 1e-20])
def test_near_zero_capacity_between_lossy_gears(offset, hang_guard):
    """A clutch of capacity ~0 on a body the stuck gears hold at rest slides with ~0 torque, without
    chattering, and the run is that of the same model without the clutch (an independent model: one component
    fewer, no friction element at that body). The first offset is the generated case; 1e-30 and 1e-25 chattered
    the same way (at t = 0.0139 s and 9.5e-4 s)."""
    case = _capacity_case(offset)
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(case)         # the energy balance and loss signs included
        assert outcome == "simulated", detail
        model, _ = build(case)
        res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
        bare = {**case, "grounds": []}
        ref_model, _ = build(bare)
        ref = ac.simulate(ac.compile_model(ref_model), T_END, x0=initial_speeds(bare), n_points=N_OUT, **RUN)
    capacity = 0.5 * 1.0 * offset                   # mu(0) * cgeo * fn_max * f_normalized
    assert np.max(np.abs(res["gnd0.tau"])) <= capacity * (1 + 1e-12)
    assert len([e for e in res.events if e.component == "gnd0"]) <= 4
    assert set(res.modes["cpl0"]) == set(res.modes["cpl1"]) == {"stuck"} == set(ref.modes["cpl1"])
    at = np.searchsorted(res.t, ref.t, side="right") - 1            # the output grid (after any event there)
    assert np.array_equal(res.t[at], ref.t)
    for name in ("j3.w", "cpl2.tau", "cpl1.tau_loss", "cpl0.tau_loss"):
        scale = np.max(np.abs(ref[name]))
        assert res[name][at] == pytest.approx(ref[name], abs=1e-6 * scale), name
    assert np.max(np.abs(res["j2.w"])) < 1e-30                      # held at rest by the stuck gears


def test_stuck_clutch_slip_is_round_off_after_its_stick(hang_guard):
    """The coupling clutch cpl0 of 'zero_force_ground_clutch_negative_loss' sticks at t = 7.1e-5 s; its slip
    speed is the difference of two bodies' speeds (not a state). After the stick it is 0 to the round-off of
    those speeds (8 ulp of the largest), and so its loss power, with the constraint torque, to that times |tau|:
    it was 5.7e-15 rad/s (-5.4e-15 W)."""
    case = ROUNDOFF_ENERGY_CASES["zero_force_ground_clutch_negative_loss"]
    with hang_guard(CASE_TIMEOUT):
        model, _ = build(case)
        res = ac.simulate(ac.compile_model(model), T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
    stick = [e.t for e in res.events if e.component == "cpl0" and e.to_mode == "stuck"]
    assert len(stick) == 1 and stick[0] < 1e-4
    after = res.t > stick[0]
    assert set(res.modes["cpl0"][after]) == {"stuck"}
    speed = max(np.max(np.abs(res["j0.w"])), np.max(np.abs(res["j1.w"])))
    round_off = 8 * np.finfo(float).eps * speed
    assert np.max(np.abs(res["cpl0.w_rel"][after])) <= round_off
    assert np.min(res["cpl0.loss_power"][after]) >= -round_off * np.max(np.abs(res["cpl0.tau"][after]))


@pytest.mark.parametrize("name", sorted(ROUNDOFF_ENERGY_CASES))
def test_zero_force_ground_clutch_energy_roundoff(name, hang_guard):
    with hang_guard(CASE_TIMEOUT):
        outcome, detail = run_case(ROUNDOFF_ENERGY_CASES[name])
    assert outcome == "simulated", detail


def _energy_case_runs():
    """'zero_force_ground_clutch_energy' on the output grid and with the short piece sampled (run_case's)."""
    case = ROUNDOFF_ENERGY_CASES["zero_force_ground_clutch_energy"]
    model, book = build(case)
    cm = ac.compile_model(model)
    coarse = ac.simulate(cm, T_END, x0=initial_speeds(case), n_points=N_OUT, **RUN)
    (a, b), = short_pieces(coarse.t)
    fine_t = np.union1d(np.linspace(0.0, T_END, N_OUT), np.linspace(a, b, 6)[1:-1])
    fine = ac.simulate(cm, T_END, x0=initial_speeds(case), t_eval=fine_t, **RUN)
    return coarse, fine, book


def test_trapezoid_error_of_a_two_point_piece(hang_guard):
    """The energy residual of 'zero_force_ground_clutch_energy' on the output grid is the trapezoid rule's error
    on its first piece [0, T], derived by hand: j0 (J = 0.5) slides on gnd0 (tau_c = 0.5 * 70 * 0.5625 =
    19.6875 N*m) under the source 3 sin(10 pi t), so w = w0 - (tau_c / J) t + 30 pi t**2 + O(t**3) (the spring's
    torque, ~1e-6 N*m, is left out). The loss power tau_c w has P'' = 2 * 30 pi tau_c, its trapezoid error
    T**3 / 12 * P''; the source power 30 pi t w + O(t**3) is 0 at both ends (the rule gives 0), its integral
    30 pi (w0 T**2 / 2 - (tau_c / J) T**3 / 3). The residual work - stored - dissipated is minus their sum. The
    stick time T is checked against the closed form of w = 0 too. With the piece sampled the residual is at
    round-off."""
    with hang_guard(CASE_TIMEOUT):
        coarse, fine, book = _energy_case_runs()
    w0, tau_c, J, A, om = 2.0 ** -9, 0.5 * 70.0 * 0.5625, 0.5, 3.0, 10 * np.pi
    from scipy.optimize import brentq
    T_stick = brentq(lambda t: w0 - tau_c / J * t + A / J * (1 - np.cos(om * t)) / om, 1e-6, 1e-4, xtol=1e-18)
    assert coarse.events[0].t == pytest.approx(T_stick, rel=1e-6)
    T = coarse.events[0].t
    beta = A / J * om / 2                                        # 30 pi
    loss_error = T ** 3 / 12 * 2 * beta * tau_c
    work_missed = A * om * (w0 * T ** 2 / 2 - tau_c / J * T ** 3 / 3)
    resid_coarse = integral(coarse.t, coarse["src0.tau"] * coarse["j0.w"])[1] - integral(
        coarse.t, sum(coarse[f"{n}.loss_power"] for n in book["losses"]))[1]
    stored = lambda r: sum(0.5 * Jk * r[f"{n}.w"] ** 2 for n, Jk in book["inertias"]) + sum(
        0.5 * c * r[f"{n}.phi_rel"] ** 2 for n, c, _ in book["springs"])
    resid_coarse -= stored(coarse)[-1] - stored(coarse)[0]
    assert resid_coarse == pytest.approx(-(loss_error + work_missed), rel=1e-3)
    assert energy_residual(coarse, book)[3] == 0.0               # the stride-2 estimate is blind there
    resid_fine, turnover, _, _ = energy_residual(fine, book)
    assert resid_fine <= 1e-9 * turnover


class _Altered:
    """A result with some of its variables replaced (for checks of the checker)."""

    def __init__(self, res, **values):
        self.t, self._res, self._values = res.t, res, {k.replace("__", "."): v for k, v in values.items()}

    def __getitem__(self, name):
        return self._values[name] if name in self._values else self._res[name]


def test_energy_check_catches_real_errors(hang_guard):
    """The checks run_case applies (check_energy) on the sampled run of 'zero_force_ground_clutch_energy': they
    pass on it, and fail on an energy error of 2 ENERGY_TOL of the turnover (gnd0's loss power 2e-4 of the
    turnover too large, integrated), on a loss power of -1e-12 W, and on the -5.4e-15 W of the creeping stuck
    clutch this file found (the allowance 1e-9 turnover + 1e-15 W is 2e-15 W here)."""
    with hang_guard(CASE_TIMEOUT):
        _, fine, book = _energy_case_runs()
    check_energy(fine, book)
    _, turnover, _, _ = energy_residual(fine, book)
    lp = fine["gnd0.loss_power"]
    dissipated = integral(fine.t, lp)[1]
    bigger = _Altered(fine, gnd0__loss_power=lp * (1 + 2 * ENERGY_TOL * turnover / dissipated))
    with pytest.raises(AssertionError, match="energy balance off"):
        check_energy(bigger, book)
    late = fine.t > 0.05
    for negative in (-1e-12, -5.4e-15):
        pulled = _Altered(fine, cpl0__loss_power=np.where(late, negative, fine["cpl0.loss_power"]))
        with pytest.raises(AssertionError, match="produced energy"):
            check_energy(pulled, book)
