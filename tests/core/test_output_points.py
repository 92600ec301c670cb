"""Output points do not change a run: the same run with `t_eval` on its own steps and their midpoints takes
the same steps and events, and its points at the steps are the run's states bit for bit (a point at a step's
end is the step's state, not the dense output there, which is a round-off apart; the next segment starts
from it)."""

import importlib

import numpy as np
import pytest

import acausal as ac
from acausal.cli import simulate_kwargs

import b4

MODELS = ["b4", "dct_shift", "msl.coupled_clutches", "clutch_hydraulics", "synchroniser_actuation"]


def _run(name):
    if name == "b4":
        return b4.stick_slip(), 1.0, dict(x0=b4.X0)
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    return ac.compile_model(mod.model()), opts.pop("t_end"), opts


def _first_rows(t):
    """Index of the first point at each distinct time of `t` (event instants have two points)."""
    return np.flatnonzero(np.concatenate(([True], t[1:] != t[:-1])))


@pytest.mark.parametrize("name", MODELS)
def test_output_points_do_not_change_the_run(name):
    cm, t_end, opts = _run(name)
    res = ac.simulate(cm, t_end, **opts)
    u = np.unique(res.t)
    assert len(u) > 50
    fine = ac.simulate(cm, t_end, t_eval=np.union1d(u, 0.5 * (u[1:] + u[:-1])), **opts)
    assert fine.stats["nsteps"] == res.stats["nsteps"]
    assert [str(e) for e in fine.events] == [str(e) for e in res.events]
    a, b = _first_rows(res.t), _first_rows(fine.t)
    on_steps = np.isin(fine.t[b], u)
    assert np.array_equal(fine.t[b][on_steps], res.t[a])
    # every state at every step, the segments' ends and event points included, bit for bit
    assert np.array_equal(np.asarray(fine.x)[b][on_steps], np.asarray(res.x)[a])
