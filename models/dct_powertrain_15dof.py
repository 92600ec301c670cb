"""15-DOF lumped-mass DCT powertrain for free-vibration analysis (Walker thesis ch. 8, reconstructed).

    engine_torque -> engine ==(crankshaft)== dmf_primary ==(dmf_spring)== dmf_secondary - clutch_drum
        clutch_drum =[clutch1]= hub1 ==(input_shaft1)== pinions1 -> mesh1/3/5 -> gear1, gear3, gear5
        clutch_drum =[clutch2]= hub2 ==(input_shaft2)== pinions2 -> mesh2/4/6 -> gear2, gear4, gear6
        gear<held by sync1> ==(sync1)== sync_hub1 ==(output_shaft1)== pinion1 -> final_drive1 -> carrier
        gear<held by sync2> ==(sync2)== sync_hub2 ==(output_shaft2)== pinion2 -> final_drive2 -> carrier
        carrier -> differential -> side_gear_l ==(half_shaft_l)== wheel_hub_l ==(tyre_sidewall_l)== tyre_l
                                                        ==(tyre_slip_l)== vehicle   (and the same on the right)

`==(x)==` is a torsional spring-damper, `=[c]=` a friction clutch, `->` a rigid gear mesh. Free gears (not held
by a synchroniser) turn with their input shaft through the mesh and are not connected to the output shaft; a
synchroniser holding a gear is a stiff spring-damper between that gear and its synchroniser hub. The topology
is built from the shift state; the clutch modes are given to `linearize` (`modes_of(state)`): the engaged clutch
is stuck, the other one is open (normal force 0, mode "free").

Degrees of freedom in the reference state "3rd_c1_sync2_4th" (15): engine; DMF primary; DMF secondary with the
clutch drum and hub 1 (clutch 1 stuck); hub 2; the odd and the even input shaft (with their gears); the two
synchroniser hubs; carrier and side gears (2: the open differential); two wheel hubs; two tyres; the vehicle.
The DOF list follows dct_physics.md section 6.1 (INFERRED); the equations of motion section 6.2.

Damping (`model(drag=...)`, Walker thesis 5.5.1 / issue 14). Two kinds, kept apart:

* drag (default `drag=True`): the elements of the drag record `acausal.models.params.drag.PLACEHOLDER_DRAG`
  (bearings, mesh friction, churning, the open clutch, the nested input shafts), each linearised at the
  state's operating point (engine speed, oil temperature; dct_physics.md section 5.6) and added by
  `acausal.models.powertrain_drag.add_drag` as a linear damper `drag_<element>` between the body it acts on
  and its reference (housing or a second body): the tangent d(tau)/d(w_rel) (`drag=True` or 'tangent'; may be
  negative where a drag falls with speed: the open clutch at 80 degC, the meshes) or the secant tau/w_rel
  ('secant', >= 0); `drag=False`: none. `drag_table(state, ...)` lists what is added.
* material (structural) damping of the shafts, the DMF arc spring, the synchronisers and the tyres: the `d` of
  each SpringDamper from the transmission record. It is not drag (it damps the twist of a spring, not the
  motion of a body against the housing or its neighbour) and stays in the model with or without drag.

PLACEHOLDER DATA: every number comes from the transmission record `acausal.models.params.transmission`
(FOUND public MathWorks values and INFERRED magnitudes, NOT the thesis' Tables 8.2/8.3, which are missing) and
the drag record (INFERRED, docs/drag.md).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import acausal as ac
from acausal import Component, Eq
from acausal.errors import ModelError
from acausal.library.rotational import Clutch, ElastoBacklash, Flange, IdealGear, Inertia, SpringDamper, Torque
from acausal.library.rotational.gears import BacklashGear
from acausal.models.params.transmission import TRANSMISSION, Transmission

REFERENCE_STATE = "3rd_c1_sync2_4th"
STATES = ("3rd_c1_sync2_4th", "4th_c2_sync1_3rd")
"""The two shift states of the free-vibration reports (any state of the same form is accepted)."""

RUN = dict(t_end=1.0, rtol=1e-7, method="BDF", max_step=5e-3,
           plot=[["engine.w", "hub1.w", "hub2.w"], ["half_shaft_l.tau", "dmf_spring.tau"], ["vehicle.w"]])


class Differential(Component):
    """Massless open (bevel-gear) differential: carrier angle = mean of the side-gear angles, equal side torques.

    2 * flange_c.phi = flange_l.phi + flange_r.phi; flange_l.tau = flange_r.tau;
    flange_c.tau + flange_l.tau + flange_r.tau = 0 (lossless: power balance with the kinematic constraint).
    Standard open-differential kinematics (e.g. Gillespie, Fundamentals of Vehicle Dynamics, ch. 2).
    """

    flange_c = Flange(doc="Carrier (ring gear) flange")
    flange_l = Flange(doc="Left side gear flange")
    flange_r = Flange(doc="Right side gear flange")

    def equations(self):
        return [*super().equations(),
                Eq(2 * self.flange_c.phi, self.flange_l.phi + self.flange_r.phi),
                Eq(self.flange_l.tau, self.flange_r.tau),
                Eq(self.flange_c.tau + self.flange_l.tau + self.flange_r.tau, 0)]


@dataclass(frozen=True)
class ShiftState:
    """Which clutch transmits torque and which gear each synchroniser holds.

    Attributes
    ----------
    gear : int
        Engaged gear (transmitting, through the stuck clutch).
    clutch : int
        The stuck clutch: 1 (odd gears) or 2 (even gears).
    sync1, sync2 : int or None
        Gear held by synchroniser 1 (odd path) and 2 (even path); None: neutral.
    """

    gear: int
    clutch: int
    sync1: int | None
    sync2: int | None

    @property
    def label(self) -> str:
        sfx = {1: "st", 2: "nd", 3: "rd"}
        other = 2 if self.clutch == 1 else 1
        held = self.sync2 if self.clutch == 1 else self.sync1
        pre = "neutral" if held is None else f"{held}{sfx.get(held, 'th')}"
        return f"{self.gear}{sfx.get(self.gear, 'th')}_c{self.clutch}_sync{other}_{pre}"


_STATE_RE = re.compile(r"^([1-6])(?:st|nd|rd|th)_c([12])_sync([12])_(?:([1-6])(?:st|nd|rd|th)|neutral)$")


def parse_state(state: str) -> ShiftState:
    """'3rd_c1_sync2_4th' -> ShiftState(gear=3, clutch=1, sync1=3, sync2=4).

    Odd gears run on clutch 1 and synchroniser 1, even gears on clutch 2 and synchroniser 2.
    """
    mt = _STATE_RE.match(str(state))
    if mt is None:
        raise ModelError(f"Shift state {state!r} is not of the form '<gear>_c<clutch>_sync<k>_<gear or neutral>'",
                         hint="e.g. '3rd_c1_sync2_4th' (3rd gear on clutch 1, synchroniser 2 holding 4th) or "
                              "'4th_c2_sync1_neutral'")
    gear, clutch, sync, pre = int(mt[1]), int(mt[2]), int(mt[3]), mt[4]
    problems = []
    if (gear % 2 == 1) != (clutch == 1):
        problems.append(f"gear {gear} runs on clutch {1 if gear % 2 else 2}, not clutch {clutch}")
    if sync == clutch:
        problems.append(f"synchroniser {sync} is on the engaged path; name the other path's synchroniser")
    held = int(pre) if pre else None
    if held is not None and (held % 2 == 1) != (sync == 1):
        problems.append(f"gear {held} is on the {'odd' if held % 2 else 'even'} path, not on synchroniser {sync}")
    if problems:
        raise ModelError(f"Invalid shift state {state!r}", problems=problems)
    s1 = gear if clutch == 1 else held
    s2 = gear if clutch == 2 else held
    return ShiftState(gear, clutch, s1, s2)


def modes_of(state: str = REFERENCE_STATE) -> dict:
    """Clutch modes of a shift state, for `linearize(..., modes=...)`: engaged stuck, the other free."""
    st = parse_state(state)
    return {f"clutch{st.clutch}": "stuck", f"clutch{3 - st.clutch}": "free"}


def dof_count(state: str = REFERENCE_STATE) -> int:
    """Degrees of freedom of the state, counted from the topology by hand (independent of the compiler).

    Rigid groups: engine, DMF primary, DMF secondary + drum, the two hubs, the two input shafts (with all their
    gears), the two synchroniser hubs, carrier + side gears (2, open differential), two wheel hubs, two tyres,
    vehicle = 16 bodies; a stuck clutch merges its hub into the drum group (-1).
    """
    parse_state(state)
    return 16 - 1


DRAG_OPTIONS = (True, False, "tangent", "secant")
"""Values of `model(drag=...)`: True = 'tangent' (the default), 'secant', False (no drag)."""


def _damping_of(drag) -> str | None:
    """'tangent', 'secant' or None (no drag) for a `drag` option; a typed error for anything else."""
    if drag is True or drag == "tangent":
        return "tangent"
    if drag is False or drag is None:
        return None
    if drag == "secant":
        return "secant"
    raise ModelError(f"dct_powertrain_15dof: drag = {drag!r} is not True, False, 'tangent' or 'secant'",
                     hint="True = 'tangent' (the linearised drag d(tau)/d(w_rel), the default), 'secant' "
                          "(tau/w_rel >= 0), False (no drag: the structural spring dampers only)")


def drag_table(state: str = REFERENCE_STATE, *, drag: bool | str = True, T_oil: float | None = None,
               engine_speed: float | None = None, tr: Transmission = TRANSMISSION):
    """The per-element drag damping `model(state, drag=..., T_oil=..., engine_speed=...)` adds: the table of
    `acausal.models.powertrain_drag.drag_table` (None for drag=False)."""
    damping = _damping_of(drag)
    if damping is None:
        return None
    from acausal.models import powertrain_drag as pdg
    return pdg.drag_table(state, T_oil=T_oil, engine_speed=engine_speed, damping=damping, tr=tr)


def model(*, state: str = REFERENCE_STATE, tr: Transmission = TRANSMISSION, drag: bool | str = True,
          T_oil: float | None = None, engine_speed: float | None = None, name: str | None = None) -> ac.Model:
    """The 15-DOF powertrain in a shift state (see the module docstring; placeholder data from `tr`).

    Parameters
    ----------
    state : str
        '<gear>_c<clutch>_sync<k>_<gear or neutral>', e.g. '3rd_c1_sync2_4th' (3rd gear on clutch 1,
        synchroniser 2 holding 4th) or '4th_c2_sync1_3rd'.
    tr : Transmission
        Parameter record (PLACEHOLDER values by default).
    drag : bool or str
        True (default) or 'tangent': the drag record's elements as linear dampers with their tangent damping
        d(tau)/d(w_rel) at the state's operating point (`acausal.models.powertrain_drag.add_drag`; negative
        values kept and flagged in `drag_table`); 'secant': tau/w_rel (>= 0); False: no drag. The structural
        dampers of the springs (transmission record) are in the model in every case.
    T_oil : float, optional
        Oil temperature [K] of the linearised drag (default: the drag record's, 80 degC).
    engine_speed : float, optional
        Engine speed [rad/s] of the drag's operating point (default: the drag record's, 2000 rpm).
    name : str, optional
        Model name (default 'dct_15dof_<state>').
    """
    st = parse_state(state)
    damping = _damping_of(drag)
    m = ac.Model(name or f"dct_15dof_{st.label}")
    torque = m.add(Torque("engine_torque", tau=tr.engine_torque))
    held = {1: st.sync1, 2: st.sync2}
    sy = tr.synchronisers

    def spring_sync(m, k, gears, sync_hub):
        if held[k] is not None:
            sync = m.add(SpringDamper(f"sync{k}", c=sy.c, d=sy.d))
            m.connect(gears[held[k]].flange_b, sync.flange_a)
            m.connect(sync.flange_b, sync_hub.flange_a)

    add_plant(m, tr, torque.flange, couple=spring_sync,
              clutch_forces={k: 1.0 if st.clutch == k else 0.0 for k in (1, 2)})
    if damping is not None:
        from acausal.models import powertrain_drag as pdg
        pdg.add_drag(m, state, T_oil=T_oil, engine_speed=engine_speed, damping=damping, tr=tr)
    return m


def add_plant(m: ac.Model, tr: Transmission, source_flange, *, couple=None, clutch_forces: dict | None = None,
              backlash: dict | None = None) -> dict:
    """Add the 15-DOF powertrain of the module docstring to `m`, driven at `source_flange` (the engine torque).

    The same components (and names) serve the free-vibration model (`model`) and the shift transients of
    `acausal.models.dct_shift_15dof`; only the gear-to-hub coupling of each output path differs.

    Parameters
    ----------
    m : Model
    tr : Transmission
        Parameter record.
    source_flange : RotationalFlange
        Flange of the engine torque source, connected to the engine inertia.
    couple : callable
        ``couple(m, k, gears, sync_hub)`` adds output path k's synchroniser between the idler gears
        (``gears``: gear number -> Inertia) and the synchroniser hub (Inertia) and connects it (not called for
        the paths in `backlash`; may be None when both are).
    clutch_forces : dict, optional
        Clutch k -> constant normalised normal force; None: the `f_normalized` inputs stay unbound (the caller
        connects its clutch hydraulics).
    backlash : dict, optional
        Output path k -> {"gear": g, "dog": {"b": ..., "phi_rel0": ...}, "mesh": {"c": ..., "d": ..., "b": ...,
        "phi_rel0": ...} or None}: elasto-backlash (acausal.library.rotational.ElastoBacklash, MSL) on path k with
        gear g engaged, instead of `couple` for that path. The dog teeth: `sync<k>` is an ElastoBacklash with the
        record's synchroniser stiffness and damping (`tr.synchronisers.c`, `.d`, as the free-vibration model's
        spring) and total backlash b [rad]: with b = 0 it is that spring. The mesh (if given): `mesh<g>` is a
        `BacklashGear` (ideal gear, then an ElastoBacklash of stiffness c [N m/rad], damping d [N m s/rad] and
        backlash b [rad] at the gear's angle) instead of the rigid IdealGear, so gear g gets its own DOF; the
        rigid plant has no mesh compliance, so with b = 0 this adds c in series (None keeps the rigid mesh);
        the optional key "component" gives a BacklashGear subclass to build instead.
        "dog": None leaves the synchroniser to `couple` (mesh backlash only). None (default): no backlash, the
        plant as before.

    Returns
    -------
    dict
        Name -> component for every component added.
    """
    e, f, c, gb, sy, v = tr.engine, tr.dmf, tr.clutches, tr.gearbox, tr.synchronisers, tr.vehicle
    _check_backlash(backlash, couple)
    n0 = set(m.components)
    add = m.add
    engine = add(Inertia("engine", J=e.J))
    crank = add(SpringDamper("crankshaft", c=e.c_crankshaft, d=e.d_crankshaft))
    primary = add(Inertia("dmf_primary", J=f.J_primary))
    arc = add(SpringDamper("dmf_spring", c=f.c, d=f.d))
    secondary = add(Inertia("dmf_secondary", J=f.J_secondary))
    drum = add(Inertia("clutch_drum", J=c.J_drum))
    m.connect(source_flange, engine.flange_a)
    m.connect(engine.flange_b, crank.flange_a)
    m.connect(crank.flange_b, primary.flange_a)
    m.connect(primary.flange_b, arc.flange_a)
    m.connect(arc.flange_b, secondary.flange_a)
    m.connect(secondary.flange_b, drum.flange_a)
    final_drives = []
    for k in (1, 2):
        kw = {} if clutch_forces is None else {"f_normalized": clutch_forces[k]}
        clutch = add(Clutch(f"clutch{k}", mu_pos=c.mu_table, peak=c.peak,
                            cgeo=c.cgeo, fn_max=tr.clutch_fn_max(k), **kw))
        hub = add(Inertia(f"hub{k}", J=c.J_hub))
        shaft = add(SpringDamper(f"input_shaft{k}", c=gb.c_input_shaft, d=gb.d_input_shaft))
        pinions = add(Inertia(f"pinions{k}", J=gb.J_input_odd if k == 1 else gb.J_input_even))
        m.connect(drum.flange_b, clutch.flange_a)
        m.connect(clutch.flange_b, hub.flange_a)
        m.connect(hub.flange_b, shaft.flange_a)
        m.connect(shaft.flange_b, pinions.flange_a)
        gears = {}
        bl = (backlash or {}).get(k)
        for g in ((1, 3, 5) if k == 1 else (2, 4, 6)):
            if bl is not None and g == bl["gear"] and bl.get("mesh") is not None:
                kw = dict(bl["mesh"])
                mesh = add(kw.pop("component", BacklashGear)(f"mesh{g}", ratio=gb.ratio(g), **kw))
            else:
                mesh = add(IdealGear(f"mesh{g}", ratio=gb.ratio(g)))
            gear = add(Inertia(f"gear{g}", J=gb.J_gear))
            m.connect(pinions.flange_b, mesh.flange_a)
            m.connect(mesh.flange_b, gear.flange_a)
            gears[g] = gear
        sync_hub = add(Inertia(f"sync_hub{k}", J=sy.J_hub))
        if bl is None or bl["dog"] is None:
            couple(m, k, gears, sync_hub)
        else:
            dog = add(ElastoBacklash(f"sync{k}", c=sy.c, d=sy.d, **bl["dog"]))
            m.connect(gears[bl["gear"]].flange_b, dog.flange_a)
            m.connect(dog.flange_b, sync_hub.flange_a)
        out = add(SpringDamper(f"output_shaft{k}", c=gb.c_output_shaft, d=gb.d_output_shaft))
        pinion = add(Inertia(f"pinion{k}", J=gb.J_output))
        fd = add(IdealGear(f"final_drive{k}", ratio=gb.final_drive))
        m.connect(sync_hub.flange_b, out.flange_a)
        m.connect(out.flange_b, pinion.flange_a)
        m.connect(pinion.flange_b, fd.flange_a)
        final_drives.append(fd)
    carrier = add(Inertia("carrier", J=gb.J_differential))
    m.connect(final_drives[0].flange_b, final_drives[1].flange_b, carrier.flange_a)
    diff = add(Differential("differential"))
    m.connect(carrier.flange_b, diff.flange_c)
    vehicle_parts = []
    for side in ("l", "r"):
        sg = add(Inertia(f"side_gear_{side}", J=gb.J_side_gear))
        hs = add(SpringDamper(f"half_shaft_{side}", c=gb.c_half_shaft, d=gb.d_half_shaft))
        wh = add(Inertia(f"wheel_hub_{side}", J=v.J_wheel_hub))
        sw = add(SpringDamper(f"tyre_sidewall_{side}", c=v.c_tyre_sidewall, d=v.d_tyre_sidewall))
        ty = add(Inertia(f"tyre_{side}", J=v.J_tyre))
        sl = add(SpringDamper(f"tyre_slip_{side}", c=v.c_tyre, d=v.d_tyre))
        m.connect(getattr(diff, f"flange_{side}"), sg.flange_a)
        m.connect(sg.flange_b, hs.flange_a)
        m.connect(hs.flange_b, wh.flange_a)
        m.connect(wh.flange_b, sw.flange_a)
        m.connect(sw.flange_b, ty.flange_a)
        m.connect(ty.flange_b, sl.flange_a)
        vehicle_parts.append(sl)
    vehicle = add(Inertia("vehicle", J=v.J))
    m.connect(vehicle_parts[0].flange_b, vehicle_parts[1].flange_b, vehicle.flange_a)
    return {n: comp for n, comp in m.components.items() if n not in n0}


def _check_backlash(backlash, couple):
    """Typed error for an `add_plant(backlash=...)` that does not fit the plant."""
    backlash = backlash or {}
    problems = []
    for k, bl in backlash.items():
        if k not in (1, 2):
            problems.append(f"path {k!r} is not 1 (odd gears) or 2 (even gears)")
            continue
        if not isinstance(bl, dict) or "gear" not in bl or "dog" not in bl:
            problems.append(f"path {k}: {bl!r} is not a dict with keys 'gear', 'dog' (and optionally 'mesh')")
            continue
        if bl["dog"] is None and couple is None:
            problems.append(f"path {k}: 'dog' is None (the synchroniser of couple) but no couple is given")
        if bl["gear"] not in ((1, 3, 5) if k == 1 else (2, 4, 6)):
            problems.append(f"path {k}: gear {bl['gear']!r} is not on this path")
    if couple is None:
        problems += [f"path {k}: no couple and no backlash entry" for k in (1, 2) if k not in backlash]
    if problems:
        raise ModelError("add_plant: invalid backlash option", problems=problems,
                         hint="backlash={2: {'gear': 2, 'dog': {'b': 0.007, 'phi_rel0': 0.0035}, 'mesh': "
                              "{'c': 9.6e5, 'd': 5.0, 'b': 0.0018, 'phi_rel0': 0.0009}}}; give couple= for the "
                              "paths without backlash")


def overall_ratio(state: str = REFERENCE_STATE, tr: Transmission = TRANSMISSION) -> float:
    """Engine speed / wheel speed in the engaged gear."""
    return tr.overall_ratio(parse_state(state).gear)


__all__ = ["model", "add_plant", "drag_table", "DRAG_OPTIONS", "modes_of", "parse_state", "dof_count", "overall_ratio",
           "ShiftState", "Differential",
           "STATES", "REFERENCE_STATE", "RUN"]
