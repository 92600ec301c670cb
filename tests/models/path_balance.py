"""The torque balance of a set of bodies of the 15-DOF plant, written from the logged torques and accelerations:
the independent check of the transmitted mesh loads in test_mesh_loads.py (the shift) and
test_dct_backlash_15dof.py (the tips)."""

import numpy as np

from acausal.models import powertrain_drag as pdg

ENGINE_SIDE = ("engine", "dmf_primary", "dmf_secondary", "clutch_drum")
PATH_GEARS = {1: (1, 3, 5), 2: (2, 4, 6)}


def external_less_inertia(res, factors, drag, inertia):
    """Sum over the bodies of `factors` (name -> reflection factor) of (external torque - J a) x factor, J =
    inertia(name). External torques: the engine source if the engine is in the set, the clutches with one side
    only in the set, every drag element of the record `drag` acting on a body of the set (-tau on its body,
    +tau on its reference body)."""
    total = np.zeros_like(res.t, dtype=float)
    for name, fac in factors.items():
        total -= inertia(name) * np.asarray(res[f"{name}.a"]) * fac
    if "engine" in factors:
        total += np.asarray(res["engine_source.tau"])
    for j in (1, 2):
        on_drum, on_hub = "clutch_drum" in factors, f"hub{j}" in factors
        if on_drum != on_hub:
            total += np.asarray(res[f"clutch{j}.tau"]) * (1.0 if on_drum else -1.0)
    for name in drag.specs():
        body, against = (pdg.BODY_MAP_15DOF[x] for x in drag.location(name))
        tau = np.asarray(res[f"drag_{name}.tau"])
        if body in factors:
            total -= tau * factors[body]
        if against in factors:
            total += tau * factors[against]
    return total
