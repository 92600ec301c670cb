"""PLACEHOLDER drag elements of the DCT (Walker thesis chapter 5) and their linearised damping per 15-DOF state.

The thesis' drag data and its Tables 5.1/5.2 (linearised drag coefficients) are MISSING
(shared/physics/dct_physics.md sections 2.1, 5.6). Every number here is a PLACEHOLDER:

* sizes INFERRED by us for a typical passenger-car 6-speed wet DCT around the public MathWorks Simscape DCT
  (FOUND gear ratios, final drive and clutch torque radius, via `acausal.models.params.transmission`): bearing mean
  diameters, gear centre distance and face widths, sump level, clutch face radii and cooling flow, the gap of
  the nested input shafts;
* Palmgren factors within the ranges of dct_physics.md section 5.1 (f0 = 2 ball, 4 roller/needle);
* the oil `DEFAULT_OIL` (INFERRED DCTF magnitudes) at 80 degC.

Layout (the bodies of `acausal.models.dct_powertrain_15dof`): odd gears 1/3/5 are idlers on output shaft 1 with
synchroniser 1, even gears 2/4/6 on output shaft 2 with synchroniser 2; both output shafts drive the carrier
through equal final-drive meshes; the odd (inner) input shaft runs inside the even (outer, hollow) one.

    python -m acausal.models.params.drag      # prints the per-state damping table (docs/drag.md)

Replace the records when the thesis values are available; `damping_tables` takes every number from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from acausal.errors import ModelError
from acausal.library.drag import (DEFAULT_OIL, DEFAULT_T_OIL, BearingDrag, ConcentricShaftDrag, GearChurning,
                                  GearMeshFriction, Oil, WetClutchDrag, damping_by_state)
from acausal.models.params.transmission import TRANSMISSION, Transmission

#: Bodies of the 15-DOF model a drag element can act on ("housing" is the ground).
BODIES = ("drum", "hub1", "hub2", "input_odd", "input_even", "output1", "output2", "carrier",
          "gear1", "gear2", "gear3", "gear4", "gear5", "gear6", "housing")


@dataclass(frozen=True)
class BearingSpec:
    """A rolling bearing: on `body`, against `against` (the housing, or the shaft an idler gear runs on)."""

    name: str
    body: str
    d_m: float                 # m, mean diameter (INFERRED)
    f0: float                  # Palmgren viscous factor (dct_physics.md 5.1 ranges)
    f1: float = 0.0008         # Palmgren load factor (ball: 0.0007-0.001, dct_physics.md 5.1)
    P1: float = 1000.0         # N, equivalent load (INFERRED, light part load)
    against: str = "housing"


@dataclass(frozen=True)
class MeshSpec:
    """A gear mesh; its friction loss acts on the driving `body` (the pinion's shaft) at pitch radius r_w."""

    name: str
    body: str
    r_w: float                 # m, working pitch radius of the pinion on `body`
    b: float = 0.018           # m, face width (INFERRED)
    T_idle: float = 1.0        # N m, torque through an unloaded (idling) mesh: the drag behind it (INFERRED)


@dataclass(frozen=True)
class ChurnSpec:
    """A gear dipping into the sump, on `body`."""

    name: str
    body: str
    R_p: float                 # m, pitch radius
    b: float                   # m, face width
    h: float                   # m, immersion depth (INFERRED sump level)


@dataclass(frozen=True)
class ClutchSpec:
    """An open wet clutch between the drum (flange_a) and its hub (flange_b)."""

    name: str
    clutch: int                # 1 (odd gears) or 2 (even gears)
    r_o: float = 0.145         # m (INFERRED around the FOUND torque radius 0.13 m)
    r_i: float = 0.115         # m
    N: float = 4.0             # oil films = FOUND friction surfaces (4)
    h: float = 2e-4            # m, film per interface (INFERRED: 0.8 mm open-pack clearance over 4 interfaces)
    Q: float = 1.0e-3 / 60     # m**3/s, cooling flow of the open clutch (INFERRED 1 L/min, demand-metered)


@dataclass(frozen=True)
class ConcentricSpec:
    """The oil-filled gap between the inner (odd, flange_a) and outer (even, flange_b) input shafts."""

    name: str = "concentric_shafts"
    r: float = 0.022           # m (INFERRED)
    L: float = 0.15            # m (INFERRED)
    c: float = 5e-4            # m, radial clearance (INFERRED)


CENTRE_DISTANCE = 0.080        # m, input to output shaft (INFERRED, a compact FWD DCT)


def _pinion_radius(ratio: float, a: float = CENTRE_DISTANCE) -> float:
    """Pitch radius of the input-shaft pinion of a gear of speed ratio `ratio` at centre distance a."""
    return a / (1.0 + ratio)


def _default_meshes(p: Transmission = TRANSMISSION) -> tuple:
    gears = tuple(MeshSpec(f"mesh{g}", "input_odd" if g % 2 else "input_even", _pinion_radius(p.gearbox.ratio(g)))
                  for g in range(1, len(p.gearbox.gear_ratios) + 1))
    fd = tuple(MeshSpec(f"final_drive{k}", f"output{k}", 0.1 / p.gearbox.final_drive, b=0.025) for k in (1, 2))
    return gears + fd


@dataclass(frozen=True)
class DCTDrag:
    """The DCT's drag elements, one record (PLACEHOLDER values; see the module docstring)."""

    oil: Oil = DEFAULT_OIL
    T_oil: float = DEFAULT_T_OIL                      # K, sump temperature (INFERRED 80 degC)
    bearings: tuple = (
        BearingSpec("brg_input_odd_1", "input_odd", 0.040, 2.0),
        BearingSpec("brg_input_odd_2", "input_odd", 0.040, 2.0),
        BearingSpec("brg_input_even_1", "input_even", 0.075, 2.0),
        BearingSpec("brg_input_even_2", "input_even", 0.075, 2.0),
        BearingSpec("brg_output1_1", "output1", 0.055, 4.0),
        BearingSpec("brg_output1_2", "output1", 0.055, 4.0),
        BearingSpec("brg_output2_1", "output2", 0.055, 4.0),
        BearingSpec("brg_output2_2", "output2", 0.055, 4.0),
        BearingSpec("brg_carrier_l", "carrier", 0.085, 4.0),
        BearingSpec("brg_carrier_r", "carrier", 0.085, 4.0),
        *(BearingSpec(f"needle_gear{g}", f"gear{g}", 0.045, 4.0, f1=0.0, against=f"output{2 - g % 2}")
          for g in range(1, 7)),
    )
    meshes: tuple = field(default_factory=_default_meshes)
    churning: tuple = (
        ChurnSpec("churn_ring_gear", "carrier", R_p=0.10, b=0.025, h=0.020),
        ChurnSpec("churn_gear1", "gear1", R_p=CENTRE_DISTANCE - _pinion_radius(TRANSMISSION.gearbox.ratio(1)),
                  b=0.018, h=0.010),
    )
    clutches: tuple = (ClutchSpec("clutch1_drag", 1), ClutchSpec("clutch2_drag", 2))
    concentric: tuple = (ConcentricSpec(),)
    engine_speed: float = 2000 * math.pi / 30         # rad/s, operating point of the tables (INFERRED 2000 rpm)

    def specs(self) -> dict:
        """Every element spec by name."""
        out = {}
        for s in (*self.bearings, *self.meshes, *self.churning, *self.clutches, *self.concentric):
            if s.name in out:
                raise ModelError(f"DCTDrag: two drag elements are named {s.name!r}", hint="give each a unique name")
            out[s.name] = s
        return out

    def elements(self) -> dict:
        """The library elements (acausal.library.drag) by name, all with this record's oil and T_oil."""
        common = dict(oil=self.oil, T_oil=self.T_oil)
        out = {}
        for name, s in self.specs().items():
            if isinstance(s, BearingSpec):
                out[name] = BearingDrag(name, d_m=s.d_m, f0=s.f0, f1=s.f1, P1=s.P1,
                                        use_support=s.against != "housing", **common)
            elif isinstance(s, MeshSpec):
                out[name] = GearMeshFriction(name, r_w=s.r_w, b=s.b, T_load=s.T_idle, **common)
            elif isinstance(s, ChurnSpec):
                out[name] = GearChurning(name, R_p=s.R_p, b=s.b, h=s.h, **common)
            elif isinstance(s, ClutchSpec):
                out[name] = WetClutchDrag(name, r_o=s.r_o, r_i=s.r_i, N=s.N, h=s.h, Q=s.Q, **common)
            else:
                out[name] = ConcentricShaftDrag(name, r=s.r, L=s.L, c=s.c, **common)
        return out

    def location(self, name: str) -> tuple[str, str]:
        """(body, against) of an element: the torque acts on `body` and, reversed, on `against`."""
        s = self.specs()[name]
        if isinstance(s, BearingSpec):
            return s.body, s.against
        if isinstance(s, (MeshSpec, ChurnSpec)):
            return s.body, "housing"
        if isinstance(s, ClutchSpec):
            return f"hub{s.clutch}", "drum"
        return "input_even", "input_odd"


PLACEHOLDER_DRAG = DCTDrag()


# -- speeds of a 15-DOF shift state ------------------------------------------------------------------------------
def body_speeds(state: str, *, engine_speed: float, p: Transmission = TRANSMISSION) -> dict:
    """Steady speeds [rad/s] of the bodies in a shift state of the 15-DOF model at engine speed `engine_speed`.

    Rigid kinematics of the state: the engaged clutch is stuck (its hub and input shaft at engine speed); both
    output shafts turn at engine speed / ratio(gear) (one ring gear, equal final drives); a gear held by its
    synchroniser turns with its output shaft, a free gear with its input shaft at input speed / ratio(gear);
    the other input shaft follows the gear its synchroniser pre-selects, or, with that synchroniser in neutral,
    is dragged up to the drum speed (assumed: the open clutch's drag has no load to slip against).
    """
    from acausal.models.dct_powertrain_15dof import parse_state
    st = parse_state(state)
    w_e = float(engine_speed)
    w_out = w_e / p.gearbox.ratio(st.gear)
    held = {1: st.sync1, 2: st.sync2}
    w_in = {st.clutch: w_e}
    other = 3 - st.clutch
    w_in[other] = w_e if held[other] is None else w_out * p.gearbox.ratio(held[other])
    sp = {"drum": w_e, "hub1": w_in[1], "hub2": w_in[2], "input_odd": w_in[1], "input_even": w_in[2],
          "output1": w_out, "output2": w_out, "carrier": w_out / p.gearbox.final_drive, "housing": 0.0}
    for g in range(1, len(p.gearbox.gear_ratios) + 1):
        path = 1 if g % 2 else 2
        sp[f"gear{g}"] = w_out if held[path] == g else w_in[path] / p.gearbox.ratio(g)
    return sp


def state_operating_point(state: str, *, record: DCTDrag = PLACEHOLDER_DRAG, p: Transmission = TRANSMISSION,
                          engine_speed: float | None = None,
                          engine_torque: float | None = None) -> tuple[dict, dict]:
    """(speeds, params) of every drag element of `record` in a shift state: w_rel = speed(body) - speed(against),
    and the mesh loads: the engaged gear's mesh carries the engine torque, its path's final drive the engine
    torque times the gear ratio (`engine_torque` [N*m], default p.engine_torque); every other mesh its idle
    torque T_idle (not listed in params)."""
    from acausal.models.dct_powertrain_15dof import parse_state
    st = parse_state(state)
    sp = body_speeds(state, engine_speed=record.engine_speed if engine_speed is None else engine_speed, p=p)
    speeds = {}
    for name in record.specs():
        body, against = record.location(name)
        speeds[name] = sp[body] - sp[against]
    T_e = p.engine_torque if engine_torque is None else float(engine_torque)
    params = {}
    for s in record.meshes:
        if s.name == f"mesh{st.gear}":
            params[s.name] = {"T_load": T_e}
        elif s.name == f"final_drive{st.clutch}":
            params[s.name] = {"T_load": T_e * p.gearbox.ratio(st.gear)}
    return speeds, params


def locked_elements(state: str, *, record: DCTDrag = PLACEHOLDER_DRAG) -> set:
    """Elements that span a rigid connection in `state` (the stuck clutch, the needle bearings of the gears the
    synchronisers hold): their w_rel is 0 and their damper is in parallel with a locked joint, so the 15-DOF
    model has no use for it."""
    from acausal.models.dct_powertrain_15dof import parse_state
    st = parse_state(state)
    held = {f"gear{g}" for g in (st.sync1, st.sync2) if g is not None}
    out = set()
    for name, s in record.specs().items():
        if isinstance(s, ClutchSpec) and s.clutch == st.clutch:
            out.add(name)
        elif isinstance(s, BearingSpec) and s.against != "housing" and s.body in held:
            out.add(name)
    return out


def damping_tables(states=None, *, record: DCTDrag = PLACEHOLDER_DRAG, p: Transmission = TRANSMISSION,
                   engine_speed: float | None = None, T_oil: float | None = None):
    """Linearised drag of every element in each 15-DOF shift state (default: the model's STATES), as one pandas
    DataFrame indexed by (state, element), with the columns of `acausal.library.drag.damping_table` plus
    `body` and `against` (where the damper goes in the 15-DOF model: against 'housing' is a diagonal term of C,
    otherwise a damper between the two bodies, dct_physics.md section 5.6) and `locked` (True where the element
    spans a rigid connection of the state, see `locked_elements`)."""
    from acausal.models.dct_powertrain_15dof import STATES
    states = tuple(STATES if states is None else states)
    ops = {s: state_operating_point(s, record=record, p=p, engine_speed=engine_speed) for s in states}
    table = damping_by_state(record.elements(), {s: op[0] for s, op in ops.items()},
                             T_oil=record.T_oil if T_oil is None else T_oil,
                             params={s: op[1] for s, op in ops.items()})
    elems = table.index.get_level_values("element")
    table.insert(1, "body", [record.location(e)[0] for e in elems])
    table.insert(2, "against", [record.location(e)[1] for e in elems])
    locked = {s: locked_elements(s, record=record) for s in states}
    table.insert(3, "locked", [e in locked[s] for s, e in table.index])
    return table


def damping_per_body(table):
    """Sum of the tangent damping per (state, body, against) pair over the elements that are not locked: the
    entries the 15-DOF model's C takes."""
    free = table[~table["locked"]]
    return free.groupby(["state", "body", "against"], sort=False)[["tau", "loss_power", "c_tangent"]].sum()


def damping_vs_temperature(state: str | None = None, temperatures=(313.15, 353.15, 373.15), *,
                           record: DCTDrag = PLACEHOLDER_DRAG, p: Transmission = TRANSMISSION,
                           engine_speed: float | None = None):
    """Per-body tangent damping [N*m*s/rad] of one state (default: the 15-DOF reference state) at several oil
    temperatures [K]: one column per temperature (in degC), rows (body, against)."""
    import pandas as pd
    from acausal.models.dct_powertrain_15dof import REFERENCE_STATE
    state = REFERENCE_STATE if state is None else state
    cols = {}
    for T in temperatures:
        t = damping_per_body(damping_tables([state], record=record, p=p, engine_speed=engine_speed, T_oil=T))
        cols[f"{T - 273.15:.0f} degC"] = t["c_tangent"].droplevel("state")
    return pd.DataFrame(cols)


def main() -> str:
    import pandas as pd
    with pd.option_context("display.width", 160, "display.max_rows", 200, "display.float_format", "{:.4g}".format):
        t = damping_tables()
        rpm = PLACEHOLDER_DRAG.engine_speed * 30 / math.pi
        head = (f"Linearised drag of the PLACEHOLDER DCT (acausal.models.params.drag) at engine speed {rpm:.0f} rpm, "
                f"oil {PLACEHOLDER_DRAG.oil.name} at {PLACEHOLDER_DRAG.T_oil - 273.15:.0f} degC\n"
                "w_rel [rad/s], tau [N m], loss_power [W], c_tangent = d(tau)/d(w_rel), c_secant = tau/w_rel "
                "[N m s/rad]\n")
        return (head + t.drop(columns=["T_oil"]).to_string() + "\n\nPer body:\n" + damping_per_body(t).to_string()
                + "\n\nc_tangent per body against oil temperature, state 3rd_c1_sync2_4th:\n"
                + damping_vs_temperature().to_string())


__all__ = ["DCTDrag", "PLACEHOLDER_DRAG", "BearingSpec", "MeshSpec", "ChurnSpec", "ClutchSpec", "ConcentricSpec",
           "BODIES", "CENTRE_DISTANCE", "body_speeds", "state_operating_point", "locked_elements", "damping_tables", "damping_vs_temperature",
           "damping_per_body"]


if __name__ == "__main__":
    print(main())
