"""A long train of ideal gears is one rigid body: its acceleration is the source torque over the inertia
reflected to the first shaft. The generated code nests as deep as the train is long (Python's parser stops
at ~200 parentheses), which the printer handles with temporaries."""

import numpy as np

import acausal as ac
from acausal.library.rotational import IdealGear, Inertia, Torque


def test_gear_train_of_99_gears_against_reflected_inertia():
    n = 99
    m = ac.Model("train")
    js = [m.add(Inertia(f"j{i}", J=1.0 + 0.01 * i)) for i in range(n + 1)]
    gs = [m.add(IdealGear(f"g{i}", ratio=1.0 + 0.001 * (i % 7))) for i in range(n)]
    src = m.add(Torque("src", tau=1.0))
    m.connect(src.flange, js[0].flange_a)
    for i, g in enumerate(gs):
        m.connect(js[i].flange_b, g.flange_a)
        m.connect(g.flange_b, js[i + 1].flange_a)
    cm = ac.compile_model(m)
    assert len(cm.state_names) == 2
    res = ac.simulate(cm, 0.01)
    R, J_eff = 1.0, 1.0
    for i in range(n):
        R *= 1.0 + 0.001 * (i % 7)
        J_eff += (1.0 + 0.01 * (i + 1)) / R ** 2
    assert np.allclose(res["j0.a"], 1.0 / J_eff, rtol=1e-12)
    assert np.allclose(res[f"j{n}.a"], 1.0 / J_eff / R, rtol=1e-12)
