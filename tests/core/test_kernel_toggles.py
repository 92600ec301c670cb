"""Relations toggled inside the compiled RK45 kernel (`_jit_kernels.segment_toggling`, `events.KERNEL_TOGGLES`)
against the event loop taking every relation crossing itself.

The kernel only speeds the loop up: it continues past a relation's crossing as the event loop would continue
after it, and the event loop then checks each toggle with its own decisions, keeping the run up to the first
toggle it would not have made. So every output time, state, discrete value, event and count must be the same
bit for bit with the kernel toggles on and off: checked on bundled models whose runs cross relations (the
shift controller's and valves' table breakpoints, backlash contacts, an elasto-gap), with a count of the
toggles taken (so that the comparison is not between two runs of the same path). The path where the event
loop does not take a toggle (its decisions would have changed a mode there) is forced at chosen toggles: the
run is then the same as well, and the kernel's counts after that toggle are taken back.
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


def _run(cm, t_end, opts, monkeypatch, toggles, only=None):
    """A run with the kernel toggles on or off; the toggles taken (kept, made) are counted."""
    monkeypatch.setattr(events, "KERNEL_TOGGLES", toggles)
    counts = {"made": 0, "kept": 0}
    take = events.HybridRunner._take_toggles

    def counted(self, sol, tog, *a):
        out = take(self, sol, tog, *a)
        counts["made"] += len(tog[0])
        counts["kept"] += out[3]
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


@pytest.mark.parametrize("name", ["dct_shift", "msl.backlash", "msl.translational_elastogap", "dct_shift_control"])
def test_kernel_toggles_give_the_event_loops_run(name, monkeypatch):
    cm, t_end, opts = _case(name)
    plain, off = _run(cm, t_end, opts, monkeypatch, False)
    fast, on = _run(cm, t_end, opts, monkeypatch, True)
    assert off == {"made": 0, "kept": 0}
    assert 0 < on["kept"] <= on["made"]      # relations were crossed inside the kernel and the loop took them
    _same_run(plain, fast)


@pytest.mark.parametrize("reject", [0, 2, 5])
def test_a_toggle_the_event_loop_would_not_make_ends_the_segment_there(reject, monkeypatch):
    """The event loop's check refuses the kernel's toggle number `reject` of every kernel call (as if a mode
    decision changed there): the segment ends at that crossing, the ordinary event iteration takes it, and the
    run, its counts of evaluations, segments, steps and guard samples included, is the one without toggles."""
    cm, t_end, opts = _case("msl.backlash")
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


@pytest.mark.parametrize("name", ["dct_shift", "msl.backlash"])
def test_the_kernels_guards_after_a_toggle_are_the_event_loops(name, monkeypatch):
    """After each toggle the kernel watches the guards with the start offsets, values at exactly 0 and
    directions that the event loop's own set-up (`HybridRunner._guard_functions`) gives a segment starting
    there, after a relation event (no component just moved): compared array for array at every toggle kept."""
    cm, t_end, opts = _case(name)
    monkeypatch.setattr(events, "RECORD_TOGGLE_GUARDS", True)
    take = events.HybridRunner._take_toggles
    compared = {"n": 0}

    def checked(self, sol, tog, gfuns, d, tmid, seg_end):
        out = take(self, sol, tog, gfuns, d, tmid, seg_end)
        rows, rels, times, states, fulls, nfevs, samples, guards, runner = tog
        W, moved = self.ev.W.copy(), self._moved
        for j in range(out[3]):
            d = d.copy()
            d[self.rel_slots[int(rels[j])]] = 1.0 - d[self.rel_slots[int(rels[j])]]
            self.ev.set_discrete(d)
            self.ev.set_time_mid(0.5 * (float(times[j]) + seg_end))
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
