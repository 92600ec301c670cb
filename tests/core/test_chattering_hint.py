"""The ChatteringError of an event iteration that does not settle names what keeps switching, also when only
relations toggle (issue 12: the hint used to read "components switching back and forth: " with nothing
after it)."""

import numpy as np
import pytest

import acausal as ac
from acausal.simulate.events import MAX_ITER, HybridRunner


class _Num:
    discrete_names = ("__rel0",)
    relation_texts = ("0 < contra.y",)


class _SelfContradictingRelation:
    """Evaluator of a model with one state and one relation whose guard has the sign that makes the relation
    flip again: guard -1 (relation true) while it is false, +1 (false) while it is true."""

    num = _Num()

    def __init__(self):
        self.d = None
        self.calls = 0

    def set_discrete(self, d):
        self.d = np.array(d, dtype=float)

    def full(self, t, x):
        self.calls += 1
        return np.concatenate([x, [1.0 if self.d[0] == 1.0 else -1.0]])


def _runner():
    r = HybridRunner.__new__(HybridRunner)
    r.ev = _SelfContradictingRelation()
    r.hybrid, r.guard_offsets, r.n = [], [], 1
    r.n_rel, r.rel_offset, r.rel_slots, r._gscale = 1, 1, [0], [0.0]
    r._ng, r._mode_k, r._rel_slots = [], [], np.array([0])      # per component (none) and the relation's slot
    return r


def test_iteration_that_only_toggles_a_relation_names_it():
    r = _runner()
    with pytest.raises(ac.ChatteringError) as exc:
        r._decide(0.5, np.array([0.0]), np.array([0.0]), False)
    assert r.ev.calls == MAX_ITER                       # it really iterated, flipping the relation each time
    assert "did not settle" in str(exc.value)
    assert "relation 0 < contra.y" in exc.value.hint
    assert exc.value.t == 0.5
