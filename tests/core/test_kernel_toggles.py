"""Relations toggled and time stops passed inside the compiled RK45 and BDF kernels
(`_jit_kernels.segment_toggling`, `_jit_bdf.bdf_segment_toggling`, `events.KERNEL_TOGGLES`,
`events.KERNEL_TIME_STOPS`) against the event loop taking every relation crossing and time event itself.

The kernels only speed the loop up: they continue past a relation's crossing or a time stop as the event loop
would continue after it, and the event loop then checks each toggle with its own decisions, keeping the run up
to the first toggle it would not have made. So every output time, state, discrete value, event and count must
be the same bit for bit with the kernel toggles on and off: checked on bundled models whose runs cross
relations (the shift controller's and valves' table breakpoints, backlash contacts, an elasto-gap, the
hydraulic valves' and synchroniser's conditions) and pass time events (schedules), with a count of the toggles
taken of each kind (so that the comparison is not between two runs of the same path). The path where the
event loop does not take a toggle (its decisions would have changed a mode there) is forced at chosen toggles:
the run is then the same as well, and the kernel's counts after that toggle are taken back.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import acausal as ac
from acausal.cli import simulate_kwargs
from acausal.simulate import events


def _case(name):
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    return ac.compile_model(mod.model()), t_end, opts


def _run(cm, t_end, opts, monkeypatch, toggles, only=None, time_stops=True):
    """A run with the kernel toggles on or off; the toggles taken (kept, made) are counted, and the time stops
    among them (kept)."""
    monkeypatch.setattr(events, "KERNEL_TOGGLES", toggles)
    monkeypatch.setattr(events, "KERNEL_TIME_STOPS", time_stops)
    counts = {"made": 0, "kept": 0, "stops made": 0, "stops kept": 0}
    take = events.HybridRunner._take_toggles

    def counted(self, sol, tog, *a):
        out = take(self, sol, tog, *a)
        counts["made"] += len(tog[0])
        counts["kept"] += out[3]
        counts["stops made"] += int(np.sum(tog[1] < 0))
        counts["stops kept"] += int(np.sum(tog[1][:out[3]] < 0))
        return out
    monkeypatch.setattr(events.HybridRunner, "_take_toggles", counted)
    if only is not None:
        monkeypatch.setattr(events.HybridRunner, "_only_toggles", only)
    res = ac.simulate(cm, t_end, **opts)
    monkeypatch.undo()
    return res, counts


def _same_run(a, b, *, nfev=True):
    assert np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x)
    assert [str(e) for e in a.events] == [str(e) for e in b.events]
    assert a.modes.keys() == b.modes.keys() and all(np.array_equal(a.modes[k], b.modes[k]) for k in a.modes)
    assert a._discrete.keys() == b._discrete.keys()
    assert all(np.array_equal(a._discrete[k], b._discrete[k]) for k in a._discrete)
    skip = {"wall_time", "real_time_factor"} | (set() if nfev else {"nfev"})
    assert {k: v for k, v in a.stats.items() if k not in skip} == {k: v for k, v in b.stats.items() if k not in skip}


# (model, method its RUN uses, time stops the kernel passes and the event loop keeps)
CASES = [("dct_shift", "RK45", 4), ("msl.backlash", "RK45", 0), ("msl.translational_elastogap", "RK45", 0),
         ("dct_shift_control", "RK45", None), ("synchroniser_actuation", "BDF", 0), ("clutch_hydraulics", "BDF", 2)]


@pytest.mark.parametrize("name,method,stops", CASES)
def test_kernel_toggles_give_the_event_loops_run(name, method, stops, monkeypatch):
    cm, t_end, opts = _case(name)
    assert opts.get("method", "RK45") == method
    plain, off = _run(cm, t_end, opts, monkeypatch, False)
    fast, on = _run(cm, t_end, opts, monkeypatch, True)
    assert set(off.values()) == {0}
    assert 0 < on["kept"] <= on["made"]      # relations were crossed inside the kernel and the loop took them
    if stops is not None:
        assert on["stops kept"] == stops
    _same_run(plain, fast)


@pytest.mark.parametrize("name", ["dct_shift", "clutch_hydraulics"])
def test_time_stops_passed_inside_give_the_run_that_stops_there(name, monkeypatch):
    """The same run with the relation toggles on and the time stops passed inside or not: the time stops
    taken inside are events of their own that change nothing, as the event loop's time events there."""
    cm, t_end, opts = _case(name)
    stop, on_stop = _run(cm, t_end, opts, monkeypatch, True, time_stops=False)
    fast, on = _run(cm, t_end, opts, monkeypatch, True)
    assert on_stop["stops made"] == 0 < on["stops kept"] <= on["stops made"]
    _same_run(stop, fast)


def test_a_time_stop_where_an_input_jumps_a_mode_guard_ends_the_kernel_call(monkeypatch):
    """synchroniser_actuation's schedule switches the solenoids at each of its time events, and at each a
    component changes mode (its events list an event at every time-event instant): the kernel finds the
    point beyond an active mode guard and does not pass the stop (no time stop made), so no kernel run in the
    wrong modes is made and dropped."""
    from acausal.simulate.evaluator import parameter_vector, time_event_times
    cm, t_end, opts = _case("synchroniser_actuation")
    fast, on = _run(cm, t_end, opts, monkeypatch, True)
    instants = time_event_times(cm, parameter_vector(cm, None), 0.0, t_end)
    assert len(instants) >= 4
    assert {round(e.t, 12) for e in fast.events} >= {round(s, 12) for s in instants}
    assert on["stops made"] == 0


@pytest.mark.parametrize("name,reject", [("msl.backlash", 0), ("msl.backlash", 2), ("msl.backlash", 5),
                                         ("dct_shift", 1), ("clutch_hydraulics", 0), ("clutch_hydraulics", 3)])
def test_a_toggle_the_event_loop_would_not_make_ends_the_segment_there(name, reject, monkeypatch):
    """The event loop's check refuses every (reject + 1)-th toggle it is asked about (as if a mode decision
    changed there): the segment ends at that crossing or time stop, the ordinary event iteration takes it, and
    the run, its counts of evaluations, Jacobians, factorisations, segments, steps and guard samples included,
    is the one without toggles (dct_shift and clutch_hydraulics: refused time stops among them)."""
    cm, t_end, opts = _case(name)
    plain, _ = _run(cm, t_end, opts, monkeypatch, False)
    check = events.HybridRunner._only_toggles
    seen = {"n": 0}

    def refuse_some(self, t, full, d_new, r, names):
        ok = check(self, t, full, d_new, r, names)
        seen["n"] += 1
        return ok and seen["n"] % (reject + 1) != 0
    fast, on = _run(cm, t_end, opts, monkeypatch, True, only=refuse_some)
    assert on["made"] > on["kept"] > (0 if reject else -1)
    _same_run(plain, fast)


@pytest.mark.parametrize("name", ["dct_shift", "clutch_hydraulics"])
def test_output_buffers_filling_at_any_point_give_the_same_run(name, monkeypatch):
    """A kernel call whose output rows run out returns and is called again with more (`jit._capacity`,
    `JitSegments._after_full`); with 3 rows to start with and 3 more at each refill this happens all through
    the run, also where the next part's first row after a toggle finds the rows full (a refill at a toggle's
    instant): the run is the one with the usual buffers, its evaluation counts included (a kernel called again
    continues from the derivative and guards it kept, or from the BDF state: it does not evaluate the point
    again)."""
    from acausal.simulate import jit
    cm, t_end, opts = _case(name)
    plain, on = _run(cm, t_end, opts, monkeypatch, True)
    refills = []
    after_full = jit.JitSegments._after_full

    def by_three(self, T, Y, te, steps, t0, t, t1, method, max_step, **kw):
        refills.append(t)
        grown = after_full(self, T, Y, te, steps, t0, t, t1, method, max_step, **kw)
        return None if grown is None else (grown[0][:T.size + 3], grown[1][:T.size + 3])
    times = []
    take = events.HybridRunner._take_toggles

    def seen(self, sol, tog, *a):
        times.extend(tog[2].tolist())
        return take(self, sol, tog, *a)
    monkeypatch.setattr(events.HybridRunner, "_take_toggles", seen)
    monkeypatch.setattr(jit, "_capacity", lambda *a: 3)
    monkeypatch.setattr(jit.JitSegments, "_after_full", by_three)
    # (not the buffers the earlier run grew to: `JitSegments._outputs`)
    monkeypatch.setattr(jit.JitSegments, "_outputs", lambda self, cap, n: (np.empty(cap), np.empty((cap, n))))
    small, on_small = _run(cm, t_end, opts, monkeypatch, True)
    assert on_small == on and on["stops kept"] > 0 and len(refills) > 200
    assert set(refills) & set(times)          # refills at a toggle's instant
    _same_run(plain, small)                   # the evaluation counts included


@pytest.mark.parametrize("name", ["dct_shift", "msl.backlash", "clutch_hydraulics"])
def test_the_kernels_guards_after_a_toggle_are_the_event_loops(name, monkeypatch):
    """After each toggle the kernel watches the guards with the start offsets, values at exactly 0 and
    directions that the event loop's own set-up (`HybridRunner._guard_functions`) gives a segment starting
    there, after a relation event or a time event (no component just moved), with the time midpoint of the
    segment up to the next time stop: compared array for array at every toggle kept, time stops among them."""
    cm, t_end, opts = _case(name)
    monkeypatch.setattr(events, "RECORD_TOGGLE_GUARDS", True)
    take = events.HybridRunner._take_toggles
    compared = {"n": 0, "stops": 0}

    def checked(self, sol, tog, gfuns, d, tmid, seg_end):
        out = take(self, sol, tog, gfuns, d, tmid, seg_end)
        rows, rels, times, states, fulls, nfevs, samples, guards, mids, counts, runner = tog
        W, moved = self.ev.W.copy(), self._moved
        bounds = [seg_end] + [float(b) for b in self._later_stops()]
        for j in range(out[3]):
            d = d.copy()
            if rels[j] >= 0:
                d[self.rel_slots[int(rels[j])]] = 1.0 - d[self.rel_slots[int(rels[j])]]
            else:
                compared["stops"] += 1
            self.ev.set_discrete(d)
            bound = min(b for b in bounds if b > float(times[j]))
            self.ev.set_time_mid(0.5 * (float(times[j]) + bound))
            self._moved, self._settled = set(), None
            gs = self._guard_functions(d, float(times[j]), states[j].copy())
            for a, b in zip(gs.arrays[1:], guards[j]):
                assert np.array_equal(np.asarray(a, dtype=float), b)
            compared["n"] += 1
        self.ev.W[:] = W
        self._moved = moved
        return out
    monkeypatch.setattr(events.HybridRunner, "_take_toggles", checked)
    ac.simulate(cm, t_end, **opts)
    assert compared["n"] > 0
    assert (compared["stops"] > 0) == (name != "msl.backlash")


def test_the_few_relations_path_takes_the_array_paths_decisions(monkeypatch):
    """`_toggled_relations` for few toggles in Python floats against its numpy form (forced with
    `FEW_TOGGLED_RELATIONS` = -1), on made-up toggles: relation toggles and time stops (-1), guards at
    exactly 0, within the round-off scale, beyond it, NaN."""
    rng = np.random.default_rng(7)

    class R:                          # the attributes the two functions read
        pass
    for trial in range(300):
        n_rel = int(rng.integers(1, 5))
        n_tog = int(rng.integers(1, 6))
        r = R()
        r.n_rel, r.rel_offset = n_rel, 2
        r._rel_slots = np.arange(n_rel) + 1
        r._gscale = np.abs(rng.normal(size=n_rel)) * rng.choice([0.0, 1.0, 1e6], size=n_rel)
        d = np.concatenate(([0.0], rng.integers(0, 2, n_rel).astype(float), [1.0]))
        rels = rng.integers(-1, n_rel, n_tog)
        fulls = rng.normal(size=(n_tog, 2 + n_rel + 1)) * rng.choice([1e-16, 1.0, 1e3], size=(n_tog, 1))
        fulls[rng.random(fulls.shape) < 0.1] = 0.0
        fulls[rng.random(fulls.shape) < 0.03] = np.nan
        few = events.HybridRunner._toggled_relations_few(r, d, rels, fulls)
        monkeypatch.setattr(events, "FEW_TOGGLED_RELATIONS", -1)
        arr = events.HybridRunner._toggled_relations(r, d, rels, fulls)
        monkeypatch.undo()
        assert np.array_equal(few[0], arr[0])
        # `_take_toggles` reads them up to the first toggle that is not ok (none after it is kept; past a NaN
        # the numpy form's scales are NaN): there they must agree
        ok = arr[2]
        upto = n_tog if ok.all() else int(np.argmin(ok)) + 1
        assert np.array_equal(few[2][:upto], ok[:upto])
        for j in range(upto):
            if ok[j]:
                assert np.array_equal(few[1][j], arr[1][j])


def test_a_later_run_writes_into_the_rows_of_the_last_and_gives_the_same_run():
    """The kernel calls of a run take the output rows the same calls of the model's last finished run grew to
    (`JitSegments._outputs`, `release`): a second run fills them again, and the first run's result, copied
    out of them before, is untouched; two runs in threads at once each make their own."""
    import concurrent.futures
    from acausal.simulate import jit
    cm, t_end, opts = _case("clutch_hydraulics")
    first = ac.simulate(cm, t_end, **opts)
    x_first, t_first = first.x.copy(), first.t.copy()
    pool = cm._memo["kernel_arrays"].get("outputs")
    assert pool and any(b is not None and b[0].size > 4096 for b in pool)      # one call ran the whole 0.5 s
    taken = {"pooled": 0}
    outputs = jit.JitSegments._outputs

    def spy(self, cap, n):
        got = outputs(self, cap, n)
        taken["pooled"] += any(b is not None and got[0] is b[0] for b in self._pool)
        return got
    jit.JitSegments._outputs = spy
    try:
        second = ac.simulate(cm, t_end, **opts)
    finally:
        jit.JitSegments._outputs = outputs
    assert taken["pooled"] >= 1
    _same_run(first, second)
    assert np.array_equal(first.x, x_first) and np.array_equal(first.t, t_first)
    with concurrent.futures.ThreadPoolExecutor(2) as pool_:
        both = list(pool_.map(lambda _: ac.simulate(cm, t_end, **opts), range(2)))
    for r in both:
        _same_run(first, r)


def test_a_time_stop_an_earlier_run_ended_a_call_at_is_not_passed_again(monkeypatch):
    """synchroniser_actuation's kernel calls end at each of its time events (a mode changes at each): a later
    run of the model passes none of them to the kernel (`JitSegments.refused`, `HybridRunner._later_stops`),
    and its run is the one with no time stops passed at all."""
    from acausal.simulate.evaluator import parameter_vector, time_event_times
    cm, t_end, opts = _case("synchroniser_actuation")
    plain, _ = _run(cm, t_end, opts, monkeypatch, True, time_stops=False)
    first, _ = _run(cm, t_end, opts, monkeypatch, True)
    instants = set(time_event_times(cm, parameter_vector(cm, None), 0.0, t_end))
    assert instants and instants <= cm._memo["kernel_arrays"]["refused_stops"]
    passed = []
    later = events.HybridRunner._later_stops

    def spy(self):
        got = later(self)
        passed.append(len(got))
        return got
    monkeypatch.setattr(events.HybridRunner, "_later_stops", spy)
    second, _ = _run(cm, t_end, opts, monkeypatch, True)
    assert passed and not any(passed)
    _same_run(plain, first)
    _same_run(plain, second)


def _stiff_after_half():
    """One relation (x < 100) and a time condition that makes der(w) = -1e12 w after t = 0.5 s: RK45 stalls
    in the part after the time stop."""
    from acausal import Component, Eq, Piecewise, Variable, der, t

    class Stiff(Component):
        x = Variable(unit="1", prefer_state=True)
        w = Variable(unit="1", prefer_state=True)

        def equations(self):
            return [*super().equations(), Eq(der(self.x), Piecewise((1.0, self.x < 100.0), (2.0, True))),
                    Eq(der(self.w), -Piecewise((1.0, t < 0.5), (1e12, True)) * self.w)]
    m = ac.Model("stiff_after_half")
    m.add(Stiff("s"))
    return ac.compile_model(m)


def _stall_message(cm, **kw):
    with pytest.raises(ac.errors.SimulationError) as err:
        ac.simulate(cm, 1.0, x0={"s.x": 0.0, "s.w": 1.0}, **kw)
    return str(err.value).splitlines()[0]


def test_a_segment_that_stalls_after_a_passed_time_stop_is_stopped_as_without_it(monkeypatch):
    """The stall check counts the steps of the part after the last toggle, from its start to its bound, as the
    event loop's segment after that time event would: the same error, at the same step, with the time stops
    passed inside or not, and on a second run of the model (whose kernel calls start with the rows the
    first grew to), and with 3 output rows to start with."""
    from acausal.simulate import jit
    cm = _stiff_after_half()
    monkeypatch.setattr(events, "KERNEL_TIME_STOPS", False)
    plain = _stall_message(cm)
    monkeypatch.setattr(events, "KERNEL_TIME_STOPS", True)
    assert "100000 steps" in plain and "from t = 0.5 s" in plain
    assert _stall_message(cm) == plain
    assert _stall_message(cm) == plain
    monkeypatch.setattr(jit, "_capacity", lambda *a: 3)
    monkeypatch.setattr(jit.JitSegments, "_outputs", lambda self, cap, n: (np.empty(cap), np.empty((cap, n))))
    assert _stall_message(cm) == plain


def test_a_torn_newton_loop_keeps_every_instant_in_the_event_loop(monkeypatch):
    """A model with a Newton block (MSL LossyGearDemo1's gear with a pulsed load: time events and relations):
    the kernels make no toggles for it (the event loop solves the block at an instant more often than the
    kernel would, and the block starts from its last solution), so its run is the event loop's."""
    from acausal.library.blocks import Pulse, Sine
    from acausal.library.rotational import Fixed, Inertia, LossyGear, Torque
    m = ac.Model("lossy_gear_pulse")
    fixed = m.add(Fixed("fixed"))
    drive = m.add(Sine("drive", amplitude=10.0, f=1.0))
    load = m.add(Pulse("load", offset=-10.0, amplitude=0.5, period=0.037, width=50.0, start_time=0.01))
    t1, t2 = m.add(Torque("torque1", use_support=True)), m.add(Torque("torque2", use_support=True))
    j1, j2 = m.add(Inertia("j1", J=1.0)), m.add(Inertia("j2", J=1.5))
    gear = m.add(LossyGear("gear", ratio=2.0, loss_table=((0.0, 0.5, 0.5, 0.0, 0.0),), use_support=True))
    m.connect(drive.y, t1.tau)
    m.connect(load.y, t2.tau)
    m.connect(t1.flange, j1.flange_a)
    m.connect(j1.flange_b, gear.flange_a)
    m.connect(gear.flange_b, j2.flange_a)
    m.connect(j2.flange_b, t2.flange)
    m.connect(t1.support, t2.support, gear.support, fixed.flange)
    cm = ac.compile_model(m)
    from acausal.compiler.stages import LinearStage
    assert any(not isinstance(s, LinearStage) for s in cm.numeric.stages)
    opts = dict(rtol=1e-8, x0={"j2.phi": 0.0, "j2.w": 0.0})
    for method in ("RK45", "BDF"):
        plain, off = _run(cm, 0.5, dict(opts, method=method), monkeypatch, False)
        fast, on = _run(cm, 0.5, dict(opts, method=method), monkeypatch, True)
        assert on["made"] == 0 and len(fast.events) >= 4
        _same_run(plain, fast)
    from acausal.simulate.evaluator import parameter_vector, time_event_times
    assert len(time_event_times(cm, parameter_vector(cm, None), 0.0, 0.5)) > 20      # the pulses' edges


@pytest.mark.parametrize("method", ["RK45", "BDF"])
def test_a_relation_crossing_at_a_time_stop_ends_the_kernel_call(method, monkeypatch):
    """A relation (x > c) that crosses a few round-offs before a step input's time event at c: the crossing
    is found at the stop itself; the kernel does not toggle it there (that would start a part of no length
    after it), the event loop takes the instant as it does without toggles: the same run."""
    from acausal import Component, Eq, Input, Parameter, Piecewise, Variable, der
    from acausal.library.blocks import Step

    class Clock(Component):
        c = Parameter(unit="1", default=1.0)
        u = Input(unit="1")
        x = Variable(unit="1", prefer_state=True)
        z = Variable(unit="1", prefer_state=True)

        def equations(self):
            return [*super().equations(), Eq(der(self.x), 1.0),
                    Eq(der(self.z), Piecewise((1.0, self.x > self.c), (0.0, True)) + self.u)]
    compared = 0
    for c in (0.5, 1.0, 0.75, 1.5):
        m = ac.Model("cross_at_stop")
        k = m.add(Clock("k", c=float(c - np.spacing(c))))
        s = m.add(Step("s", start_time=c, height=2.0))
        m.connect(s.y, k.u)
        cm = ac.compile_model(m)
        opts = dict(method=method, x0={"k.x": 0.0, "k.z": 0.0})
        plain, _ = _run(cm, 3.0, opts, monkeypatch, False)
        fast, _ = _run(cm, 3.0, opts, monkeypatch, True)
        _same_run(plain, fast)
        compared += 1
    assert compared == 4
