"""Gear-mesh and dog-tooth backlash in the lumped DCT powertrain: tip-in, tip-out and shifts (Walker thesis ch. 11).

Plant: the lumped powertrain of `dct_shift_control` (engine map with its throttle input, DMF, clutch drum, the two
clutches, the shared driveline spring, wheels, vehicle with tyre slip), with the rigid gearbox of
`dct_powertrain_4dof.add_gearbox` opened up on each path into

    hub k -> path k: BacklashGear(ratio, mesh c, d, b) -> idler k (the engaged output-shaft gear)
          -> dog k: ElastoBacklash(dog-tooth c, d, b) -> output (synchroniser hubs, output shafts, carrier)

so each path gains the idler's DOF and the two compliant contacts (mesh and synchroniser dog teeth), each with a
dead zone of total width b (dct_physics.md 8.1; MSL ElastoBacklash: pushes only, damping limited by the spring
torque). The idler inertia is taken out of the hub's reflected inertia, so the total inertia is the rigid one.
Stiffness, damping and backlash are seen at the idler (output-shaft) angle, from `models/params/backlash.py`
(PLACEHOLDER: mesh stiffness from an ISO 6336 magnitude, dog teeth from the transmission record, clearances
INFERRED; the thesis' Table 11.1 is MISSING).

Scenarios (`model(scenario=...)`):

* "tip_in" / "tip_out": fixed gear (record.gear, clutch stuck at full force, the next gear pre-selected on the
  other path with its clutch open: the idle path, loaded only by its inertia and its drag), throttle through the
  raised-cosine ramp of
  dct_physics.md 8.2 (`CosineRamp`, runtime parameters u0, u1, t0, duration) from the closed-throttle coast
  torque to throttle_high (tip-in) or back (tip-out); the drive flank changes, so every contact opens and
  closes again: the clunk (impact torque, torque rate) and the shuffle (the first driveline mode) that follows;
* "shift": the 3-4 power-on upshift of `dct_shift_control` (chapter-9 torque controller, reduced hydraulics)
  on this gearbox, built by `dct_shift_control.model(gearbox=shift_gearbox(contacts))`. Without drag the
  on-coming path's contacts change flank in the torque phase; with drag its open clutch holds it on the drive
  flank before the shift, and the off-going path changes flank after the hand-over instead.

Drag (`drag=True`, the default, as dct_shift_control; Walker thesis ch. 5): the nonlinear elements of the drag
record `acausal.models.params.drag.PLACEHOLDER_DRAG` (INFERRED) on the bodies of `add_drag_elements` of
dct_powertrain_4dof (`add_backlash_drag`: the churning of a pre-selected gear on its idler). The drag of the
open clutch (drum to idle hub) preloads the idle path: it pushes it onto the drive flank whenever the drum turns
faster than the idle hub (`quasi_static` includes every drag torque). It does not stop the rattle: the shuffle's
output-shaft acceleration times the idle path's inertia exceeds that preload (a few N m), so the idle mesh keeps
opening. `drag=False`: no drag (the runs of the model before the drag).

Contact changes are state events of each ElastoBacklash's relations D = +-b/2, located by the solver; the
element has no modes, so they are not listed in `res.events`: `contact_events` reads them from the result, at
the located instants (held twice in res.t).

`backlash` scales the record's backlash (1 = nominal, 0 = the contact springs without gaps); `backlash=None`
is the plain model (the rigid gearbox of add_gearbox). Every element's b and phi_rel0 is a runtime parameter:
phi_rel0 = s b / 2 puts the initial contact flank (sign s) at phi_rel = -T / c whatever b, so one compiled
model and one initial state serve a whole backlash study (`backlash_study`, through `ac.sweep`).

The 15-DOF plant (`model(plant='15dof')`, tips only): the powertrain of `dct_powertrain_15dof.add_plant` in the
state `state_15dof` (record.gear on its clutch, the next gear held by the other synchroniser), with
`add_plant(backlash=...)`: each held gear's mesh a BacklashGear (the record's mesh stiffness, damping and
backlash at the gear's angle; the plant's meshes are rigid, so this adds the mesh compliance and the gear's DOF)
and each synchroniser's dog teeth an ElastoBacklash with the plant's synchroniser spring (with b = 0 the
free-vibration model's spring; `meshes=False` keeps the rigid meshes). Road load of dct_shift_15dof, drag by
`powertrain_drag.add_drag(state, linearised=False)`; mesh loads (`mesh_loads`): 'transmitted' (the default) loads
the held gears' meshes by their contact torque and both final drives by their path's dog-teeth torque
(`TransmittingBacklashGear`, `TransmittingElastoBacklash`; the keys of `dct_shift_15dof.transmitted_meshes`), so
they follow the tip and the flank changes; 'static' keeps the state's constant loads. The quasi-static start is
walked through the 15-DOF chain (`quasi_static_15dof`, iterated to its own transmitted loads); the contacts are
`contact_names('15dof')` (mesh<g>.backlash, sync<k>); the shuffle reference is the free-vibration model's lowest mode
(`free_vibration_shuffle`). RK45 through the compiled segment kernel, chosen by measurement
(benchmarks/backlash_15dof.py: 10-20 x faster than BDF on these runs).

Run: `python -m acausal.models.dct_backlash --scenario all --out out` writes `<out>/dct_backlash.md` and plots
(`--plant 4dof` or `15dof` for one plant).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import sys
from pathlib import Path

import numpy as np

import acausal as ac
from acausal import Component, Eq, Output, Parameter, Piecewise, cos, pi, t
from acausal.library.powertrain import engine_from_record
from acausal.library.rotational import Clutch, ElastoBacklash, IdealGear, Inertia, SpringDamper
from acausal.library.rotational.gears import BacklashGear
from acausal.models import dct_shift_control as sc
from acausal.models.dct_powertrain_4dof import Reduced4DOF, _coordinates, add_drag_elements
from acausal.models.params.backlash import BACKLASH, BacklashRecord
from acausal.models.params.transmission import TRANSMISSION, Transmission

SCENARIOS = ("tip_in", "tip_out", "shift")
SHIFT = "3-4"
"""The shift of the "shift" scenario (power-on upshift, chapter-9 torque controller)."""


class CosineRamp(Component):
    """Raised-cosine ramp (dct_physics.md 8.2): y = u0 before t0, u1 after t0 + duration, and in between

        y = u0 + (u1 - u0) (1 - cos(pi (t - t0) / duration)) / 2

    (zero slope at both ends; the two kinks are time events)."""

    u0 = Parameter(unit="1", doc="Value before t0")
    u1 = Parameter(unit="1", doc="Value after t0 + duration")
    t0 = Parameter(unit="s", doc="Start of the ramp", min=0.0)
    duration = Parameter(unit="s", doc="Ramp duration", min=0.0, min_exclusive=True)
    y = Output(unit="1", doc="Ramp signal")

    def equations(self):
        s = (1 - cos(pi * (t - self.t0) / self.duration)) / 2
        return [*super().equations(),
                Eq(self.y, Piecewise((self.u0, t < self.t0), (self.u0 + (self.u1 - self.u0) * s,
                                                              t < self.t0 + self.duration), (self.u1, True)))]


class TransmittingElastoBacklash(ElastoBacklash):
    """The 15-DOF tips' dog teeth (`ElastoBacklash`, flange_a the gear, flange_b the synchroniser hub) with the
    torque they pass from the gear to the hub as an output signal, tau_transmitted = -tau (drive positive, the
    sign of `dct_shift_15dof.TransmittingSynchroniser.tau_transmitted`): a function of the states (deflection and
    its rate), so the mesh friction it loads forms no algebraic loop; 0 while the teeth are in their gap."""

    tau_transmitted = Output(unit="N*m", doc="Torque of the dog teeth, gear to hub (= -tau, drive positive)")

    def equations(self):
        return [*super().equations(), Eq(self.tau_transmitted, -self.tau)]


class TransmittingBacklashGear(BacklashGear):
    """The 15-DOF tips' held-gear mesh (`BacklashGear`: ideal gear, then the elasto-backlash at the gear's angle)
    with the mesh's contact torque as an output signal, tau_transmitted = -backlash.tau (pinion to gear, drive
    positive; a function of the contact's deflection and rate, 0 in the gap). The library gear builds the
    contact from `contact_class` (here `TransmittingElastoBacklash`); this build only connects its output."""

    tau_transmitted = Output(unit="N*m", doc="Contact torque of the mesh at the gear's angle, pinion to gear "
                                             "(= -backlash.tau, drive positive)")

    contact_class = TransmittingElastoBacklash

    def build(self):
        super().build()
        self.connect(self.components["backlash"].tau_transmitted, self.tau_transmitted)


class TransmittingSpringDamper(SpringDamper):
    """The free-vibration model's synchroniser spring (plain 15-DOF tips) with tau_transmitted = -tau as
    `TransmittingElastoBacklash`."""

    tau_transmitted = Output(unit="N*m", doc="Torque of the synchroniser spring, gear to hub (= -tau)")

    def equations(self):
        return [*super().equations(), Eq(self.tau_transmitted, -self.tau)]


# -- the gearbox with backlash ------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PathContacts:
    """Contact values of one path at the idler angle: mesh and dog-tooth stiffness [N m/rad], damping
    [N m s/rad], total backlash [rad] and the sign of the initially loaded flank (+1: the path drives the
    output, -1: the output drives the path)."""

    c_mesh: float
    d_mesh: float
    b_mesh: float
    c_dog: float
    d_dog: float
    b_dog: float
    flank: int = 1


def path_contacts(p: Reduced4DOF, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *,
                  backlash: float = 1.0, flanks=(1, 1)) -> dict:
    """The two paths' contacts {1: PathContacts, 2: ...} for the pre-selected gears p.gears, backlash scaled."""
    return {k: PathContacts(c_mesh=rec.c_mesh(g, tr), d_mesh=rec.d_mesh, b_mesh=backlash * rec.b_mesh(g, tr),
                            c_dog=rec.c_dog, d_dog=rec.d_dog, b_dog=backlash * rec.b_dog, flank=flanks[k - 1])
            for k, g in ((1, p.gears[0]), (2, p.gears[1]))}


def add_backlash_gearbox(m: ac.Model, p: Reduced4DOF, tr: Transmission = TRANSMISSION, *, contacts: dict,
                         clutch_inputs: dict | None = None):
    """`dct_powertrain_4dof.add_gearbox` with a mesh and a dog-tooth elasto-backlash on each path (see the module
    docstring); the same component names (clutch_drum, clutch1/2, hub1/2, path1/2, output, final_drive,
    driveline) plus idler1/2 and dog1/2. Returns (drum, driveline spring)."""
    gb = tr.gearbox
    drum = m.add(Inertia("clutch_drum", J=p.J_drum))
    output = m.add(Inertia("output", J=p.J_output))
    fd = m.add(IdealGear("final_drive", ratio=p.final_drive))
    spring = m.add(SpringDamper("driveline", c=p.c_driveline, d=p.d_driveline))
    cl = tr.clutches
    for k, J, ratio in ((1, p.J_hub1, p.ratio1), (2, p.J_hub2, p.ratio2)):
        c = contacts[k]
        kw = {} if clutch_inputs is None else {"f_normalized": clutch_inputs[k]}
        clutch = m.add(Clutch(f"clutch{k}", mu_pos=cl.mu_table, peak=cl.peak, cgeo=cl.cgeo,
                              fn_max=tr.clutch_fn_max(k), **kw))
        hub = m.add(Inertia(f"hub{k}", J=J - gb.J_gear / ratio ** 2))     # the engaged idler moves to idler k
        mesh = m.add(BacklashGear(f"path{k}", ratio=ratio, c=c.c_mesh, d=c.d_mesh, b=c.b_mesh,
                                  phi_rel0=c.flank * c.b_mesh / 2))
        idler = m.add(Inertia(f"idler{k}", J=gb.J_gear))
        dog = m.add(ElastoBacklash(f"dog{k}", c=c.c_dog, d=c.d_dog, b=c.b_dog, phi_rel0=c.flank * c.b_dog / 2))
        m.connect(drum.flange_b, clutch.flange_a)
        m.connect(clutch.flange_b, hub.flange_a)
        m.connect(hub.flange_b, mesh.flange_a)
        m.connect(mesh.flange_b, idler.flange_a)
        m.connect(idler.flange_b, dog.flange_a)
        m.connect(dog.flange_b, output.flange_a)
    m.connect(output.flange_b, fd.flange_a)
    m.connect(fd.flange_b, spring.flange_a)
    return drum, spring


def shift_gearbox(contacts: dict):
    """The gearbox builder with backlash for `dct_shift_control.add_plant` / `model(gearbox=...)`:
    `add_backlash_gearbox` with the given contacts and add_gearbox's signature (m, p, tr, *, clutch_inputs)."""
    return functools.partial(add_backlash_gearbox, contacts=contacts)


# -- drag ----------------------------------------------------------------------------------------------------------
def _drag_record(record=None):
    from acausal.models.params.drag import PLACEHOLDER_DRAG
    return PLACEHOLDER_DRAG if record is None else record


def _idler_drag(p: Reduced4DOF, record=None) -> dict:
    """Churning elements of the record on a pre-selected gear: element name -> path k whose idler it turns with."""
    from acausal.models.params.drag import ChurnSpec
    rec = _drag_record(record)
    return {s.name: k for s in rec.specs().values() if isinstance(s, ChurnSpec)
            for k in (1, 2) if s.body == f"gear{p.gears[k - 1]}"}


def drag_elements(p: Reduced4DOF, record=None) -> list:
    """Names of the record's elements in the model ('drag_' prefix left off): all but the needle bearings of the
    two pre-selected gears (held to their output shaft by the synchroniser: no relative speed in the 4-DOF rule
    of `dct_powertrain_4dof.add_drag_elements`)."""
    from acausal.models.params.drag import BearingSpec
    rec = _drag_record(record)
    return [n for n, s in rec.specs().items()
            if not (isinstance(s, BearingSpec) and s.against != "housing" and s.body in {f"gear{g}" for g in p.gears})]


def add_backlash_drag(m: ac.Model, p: Reduced4DOF, tr: Transmission = TRANSMISSION, *, record=None) -> list:
    """The drag elements of `record` (default PLACEHOLDER_DRAG) on the gearbox with backlash: those of
    `dct_powertrain_4dof.add_drag_elements` on the same bodies (open clutches drum -> hub k, nested input shafts
    hub1 - hub2, input-shaft bearings and pinion meshes on the hubs, output-shaft bearings and final-drive meshes
    on the output, carrier bearings and ring-gear churning on the final drive's output flange, the free idler
    gears' needle bearings and churning at w_hub / r_g through an ideal gear from their hub), except the churning
    of a pre-selected gear, which here is idler k itself (after the mesh, before the dog teeth) and gets it.
    Returns the element names."""
    from acausal.library.drag import GearChurning
    from acausal.models.powertrain_drag import PREFIX
    rec = _drag_record(record)
    on_idler = _idler_drag(p, rec)
    rest = dataclasses.replace(rec, churning=tuple(s for s in rec.churning if s.name not in on_idler))
    names = add_drag_elements(m, p, tr, record=rest)
    for name, k in on_idler.items():
        s = rec.specs()[name]
        e = m.add(GearChurning(PREFIX + name, R_p=s.R_p, b=s.b, h=s.h, oil=rec.oil, T_oil=rec.T_oil))
        m.connect(m.components[f"idler{k}"].flange_b, e.flange)
        names.append(e.name)
    return names


def drag_torques(p: Reduced4DOF, w_drum: float, w_out: float, tr: Transmission = TRANSMISSION, *, record=None,
                 backlash: bool = True) -> dict:
    """Torque [N m] the drag elements exert on each body of the model (clutch_drum, hub1, hub2, output, idler1,
    idler2; each in its own coordinate, positive forward) with the gearbox turning rigidly at output-shaft speed
    w_out and the drum at w_drum: every element's own law (acausal.library.drag) at its relative speed, the
    reaction on its reference body, reflected by the speed factor of the body it turns with (a free gear at
    w_hub / r_g: 1 / r_g on its hub, the carrier: 1 / final drive on the output). backlash=False: the rigid
    gearbox (a pre-selected gear's churning on its hub)."""
    rec = _drag_record(record)
    co = _coordinates(p, tr)
    speed = {"clutch_drum": w_drum, "hub1": p.ratio1 * w_out, "hub2": p.ratio2 * w_out, "output": w_out}
    w = {body: 0.0 if B is None else f * speed[B] for body, (B, f) in co.items()}
    on_idler = _idler_drag(p, rec) if backlash else {}
    Q = {n: 0.0 for n in ("clutch_drum", "hub1", "hub2", "output", "idler1", "idler2")}
    elements = rec.elements()
    for name in drag_elements(p, rec):
        body, against = rec.location(name)
        tau = elements[name].torque(w[body] - w[against])
        for b, sign in ((body, -1.0), (against, 1.0)):
            B, f = co[b]
            if B is None:
                continue
            if name in on_idler:
                B, f = f"idler{on_idler[name]}", 1.0
            Q[B] += sign * f * tau
    return Q


# -- quasi-static state ---------------------------------------------------------------------------------------------
def _check(scenario, backlash, drag=True):
    if drag not in (True, False):
        raise ac.ModelError(f"dct_backlash: drag = {drag!r} is not True or False",
                            hint="drag=True (the drag elements of acausal.models.params.drag, the default) or "
                                 "drag=False (no drag)")
    if scenario not in SCENARIOS:
        raise ac.ModelError(f"dct_backlash: scenario {scenario!r} is not one of {', '.join(SCENARIOS)}",
                            hint="model(scenario='tip_in'), 'tip_out' or 'shift'")
    if backlash is not None and (isinstance(backlash, bool) or not isinstance(backlash, (int, float))
                                 or not math.isfinite(backlash) or backlash < 0):
        raise ac.ParameterError(f"dct_backlash: backlash = {backlash!r} is not a scale factor >= 0",
                                problems=[f"backlash = {backlash!r} (multiplies the record's mesh and dog "
                                          "backlash path*.b, dog*.b)"],
                                hint="1.0 = the record's backlash, 0 = contact springs without gaps, "
                                     "None = the plain rigid gearbox")


def plant_params(scenario: str, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION) -> Reduced4DOF:
    """The reduced powertrain of a scenario (dct_shift_control's: half shafts and sidewalls in the driveline
    spring, tyre slip in the vehicle): the tips in record.gear with the next gear pre-selected, the shift in
    its two gears."""
    a, b = sc._shift_pair(SHIFT) if scenario == "shift" else (rec.gear, rec.gear + 1 if rec.gear < 6 else 5)
    return sc._plant_params(tr, a, b)


def engaged_clutch(scenario: str, rec: BacklashRecord = BACKLASH) -> int:
    """The clutch stuck at the start (the tips' gear, the shift's old gear)."""
    return sc._clutch_of(sc._shift_pair(SHIFT)[0] if scenario == "shift" else rec.gear)


def throttles(scenario: str, rec: BacklashRecord = BACKLASH) -> tuple:
    """(start, end) throttle of a scenario (the shift runs at a constant 0.5, as dct_shift_control)."""
    if scenario == "tip_in":
        return rec.throttle_low, rec.throttle_high
    if scenario == "tip_out":
        return rec.throttle_high, rec.throttle_low
    return 0.5, 0.5


def quasi_static(scenario: str, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *,
                 drag: bool = True) -> dict:
    """The powertrain accelerating (or coasting) uniformly in the start gear, clutch stuck, the other clutch open:
    speeds and the torque every element transmits downstream [N m] (element: path k and dog k at the idler angle,
    'dmf', 'driveline', 'tyre'). From the records alone: T_e i = J_tot alpha + T_road + T_drag (T_drag: the drag
    power of `drag_torques` at these speeds over the wheel speed), then each torque from the inertias and the
    drag torques behind it. The idle path is carried along by the output: its inertia loads the coast flank when
    the vehicle accelerates, the drag of its open clutch (drum faster than its hub in the lower gear) pushes it
    onto the drive flank."""
    _check(scenario, None, drag)
    p = plant_params(scenario, rec, tr)
    v = tr.vehicle
    k = engaged_clutch(scenario, rec)
    if scenario == "shift":
        op = sc.operating_point(SHIFT, tr, throttle=0.5)
        w_e, T_e = op["w_engine"], op["T_engine"]
    else:
        w_e = rec.engine_speed
        T_e = tr.engine.mean_torque(w_e, throttles(scenario, rec)[0])
    fd, ratio = p.final_drive, {1: p.ratio1, 2: p.ratio2}
    J_hub = {1: p.J_hub1 - tr.gearbox.J_gear / p.ratio1 ** 2, 2: p.J_hub2 - tr.gearbox.J_gear / p.ratio2 ** 2}
    J_gear = tr.gearbox.J_gear
    i_tot = ratio[k] * fd
    w_wheel = w_e / i_tot
    J_wheels = 2 * (v.J_wheel_hub + v.J_tyre)
    J_tot = (p.J_engine + p.J_drum) * i_tot ** 2 + p.J_gearbox + J_wheels + v.J
    speed = w_wheel * v.tyre_radius
    w_out = w_wheel * fd
    w_body = {"clutch_drum": w_e, "hub1": w_out * p.ratio1, "hub2": w_out * p.ratio2, "output": w_out,
              "idler1": w_out, "idler2": w_out}
    Q = drag_torques(p, w_e, w_out, tr) if drag else dict.fromkeys(w_body, 0.0)
    T_drag = -sum(Q[b] * w_body[b] for b in w_body) / w_wheel    # at the wheel: the drag power / wheel speed
    alpha = (T_e * i_tot - v.road_torque(speed) - T_drag) / J_tot        # wheel acceleration
    a_out = alpha * fd
    T = {"tyre": v.J * alpha + v.road_torque(speed)}
    T["driveline"] = T["tyre"] + J_wheels * alpha
    into_output = T["driveline"] / fd + p.J_output * a_out - Q["output"]
    idle = 3 - k
    T[f"path{idle}"] = ratio[idle] * (Q[f"hub{idle}"] - J_hub[idle] * ratio[idle] * a_out)
    T[f"dog{idle}"] = T[f"path{idle}"] + Q[f"idler{idle}"] - J_gear * a_out
    T[f"dog{k}"] = into_output - T[f"dog{idle}"]
    T[f"path{k}"] = T[f"dog{k}"] + J_gear * a_out - Q[f"idler{k}"]
    T["clutch"] = T[f"path{k}"] / ratio[k] + J_hub[k] * ratio[k] * a_out - Q[f"hub{k}"]
    T["dmf"] = T_e - p.J_engine * alpha * i_tot
    return dict(T=T, T_engine=T_e, alpha=alpha, w_engine=w_e, w_out=w_out, w_wheel=w_wheel, v=speed,
                w_hub={1: w_out * p.ratio1, 2: w_out * p.ratio2}, engaged=k, p=p, drag=Q, T_drag=T_drag)


def flanks(scenario: str, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *,
           drag: bool = True) -> tuple:
    """Sign of the initially loaded flank of path 1 and path 2 (+1 drive, -1 coast)."""
    T = quasi_static(scenario, rec, tr, drag=drag)["T"]
    return tuple(1 if T[f"dog{k}"] >= 0 else -1 for k in (1, 2))


def initial_state(scenario: str = "tip_in", *, backlash: float | None = 1.0, drag: bool = True,
                  rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, plant: str = "4dof",
                  meshes: bool = True, mesh_loads: str | None = None) -> dict:
    """x0 for simulate(): the quasi-static state of `quasi_static` (every contact loaded on its flank, at
    phi_rel = -T / c with phi_rel0 = flank b / 2, independent of b; with drag against the drag torques); the
    shift adds dct_shift_control's actuator and controller states (`controller_initial_state`). plant='15dof':
    `initial_state_15dof` (`mesh_loads` as `model`)."""
    _check(scenario, backlash, drag)
    _check_plant(plant, scenario, meshes)
    _check_mesh_loads(mesh_loads, drag, plant)
    if plant == "15dof":
        return initial_state_15dof(scenario, backlash=backlash, drag=drag, rec=rec, tr=tr, meshes=meshes,
                                   mesh_loads=mesh_loads)
    qs = quasi_static(scenario, rec, tr, drag=drag)
    p, T = qs["p"], qs["T"]
    v = tr.vehicle
    x0 = sc.controller_initial_state(SHIFT, tr) if scenario == "shift" else {}
    x0.update({"engine.w": qs["w_engine"], "clutch_drum.w": qs["w_engine"], "output.w": qs["w_out"],
               "wheels.w": qs["w_wheel"], "vehicle.w_body": qs["w_wheel"], "dmf.phi_rel": -T["dmf"] / p.c_dmf,
               "driveline.phi_rel": -T["driveline"] / p.c_driveline, "vehicle.phi_tyre": T["tyre"] / (2 * v.c_tyre),
               "dmf.w_rel": 0.0, "driveline.w_rel": 0.0})
    if backlash is None:
        return x0
    con = path_contacts(p, rec, tr, backlash=backlash, flanks=flanks(scenario, rec, tr, drag=drag))
    for k in (1, 2):
        x0.update({f"hub{k}.w": qs["w_hub"][k], f"idler{k}.w": qs["w_out"],
                   f"path{k}.backlash.phi_rel": -T[f"path{k}"] / con[k].c_mesh, f"path{k}.backlash.w_rel": 0.0,
                   f"dog{k}.phi_rel": -T[f"dog{k}"] / con[k].c_dog, f"dog{k}.w_rel": 0.0})
    return x0


# -- the 15-DOF plant -------------------------------------------------------------------------------------------
PLANTS = ("4dof", "15dof")
"""Values of `model(plant=...)`: the lumped shift plant of dct_shift_control ('4dof', the default) or the 15-DOF
powertrain of `dct_powertrain_15dof.add_plant` ('15dof'; tip-in and tip-out)."""


def _check_plant(plant, scenario, meshes=True):
    if meshes not in (True, False):
        raise ac.ModelError(f"dct_backlash: meshes = {meshes!r} is not True or False",
                            hint="meshes=True (mesh and dog-tooth backlash, the default) or False (15-DOF only: "
                                 "the rigid meshes, dog-tooth backlash only)")
    if not meshes and plant != "15dof":
        raise ac.ModelError("dct_backlash: meshes=False needs plant='15dof'",
                            hint="the 4-DOF gearbox with backlash always has its mesh contacts; meshes=False "
                                 "keeps the 15-DOF plant's rigid meshes")
    if plant not in PLANTS:
        raise ac.ModelError(f"dct_backlash: plant = {plant!r} is not one of {', '.join(PLANTS)}",
                            hint="'4dof' (the lumped shift plant, the default) or '15dof' (the 15-DOF powertrain)")
    if plant == "15dof" and scenario == "shift":
        raise ac.ModelError("dct_backlash: scenario 'shift' is not built on plant '15dof'",
                            hint="the 15-DOF plant runs 'tip_in' and 'tip_out'; the shift with backlash runs on "
                                 "plant='4dof' (the 15-DOF shift without backlash: acausal.models.dct_shift_15dof)")


MESH_LOADS = ("static", "transmitted")
"""`model(plant='15dof', mesh_loads=...)` with drag=True: 'transmitted' (the default) or 'static' (see `model`)."""


def _check_mesh_loads(mesh_loads, drag, plant="15dof"):
    """The effective mesh-load option: None -> 'transmitted' for the 15-DOF plant with drag, else None."""
    if mesh_loads is None:
        return "transmitted" if plant == "15dof" and drag is True else None
    if mesh_loads not in MESH_LOADS:
        raise ac.ModelError(f"dct_backlash: mesh_loads = {mesh_loads!r} is not one of {', '.join(MESH_LOADS)}",
                            hint="'transmitted' (the meshes' friction loaded by the torque the held gears "
                                 "transmit) or 'static' (the state's constant loads)")
    if plant != "15dof":
        raise ac.ModelError(f"dct_backlash: mesh_loads = {mesh_loads!r} needs plant='15dof' (plant = {plant!r})",
                            hint="the 4-DOF plant's drag keeps every mesh at its idle load; leave mesh_loads out")
    if drag is not True:
        raise ac.ModelError(f"dct_backlash: mesh_loads = {mesh_loads!r} needs drag=True (drag = {drag!r})",
                            hint="the mesh loads belong to the drag record's mesh-friction elements")
    return mesh_loads


def tips_shift(rec: BacklashRecord = BACKLASH) -> str:
    """The held gears of the tips as a shift 'a-b' (record.gear, then the pre-selected gear, `gears_15dof`), the
    key of `dct_shift_15dof.transmitted_meshes`."""
    a = rec.gear
    return f"{a}-{a + 1 if a < 6 else 5}"


def transmitted_loads_15dof(rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION) -> dict:
    """Mesh element -> (path k, k_in) of the tips with mesh_loads='transmitted': `dct_shift_15dof.
    transmitted_meshes` of the two held gears: each held gear's mesh (k_in = 1/ratio: the torque at the gear's
    angle reflected to the pinion its friction acts on), loaded by its own contact torque
    (`TransmittingBacklashGear`; with the rigid meshes, backlash=None or meshes=False, by its path's dog-teeth
    torque), and both final drives (k_in = 1), loaded by their path's dog-teeth torque
    (`TransmittingElastoBacklash`, `TransmittingSpringDamper`)."""
    from acausal.models.dct_shift_15dof import transmitted_meshes
    return transmitted_meshes(tips_shift(rec), tr)


def gears_15dof(rec: BacklashRecord = BACKLASH) -> dict:
    """Output path k -> the gear its synchroniser holds in the tips: record.gear on its clutch's path, the next
    gear (the one below in 6th) pre-selected on the other path (as `plant_params`)."""
    a = rec.gear
    b = a + 1 if a < 6 else 5
    return {1 if a % 2 else 2: a, 1 if b % 2 else 2: b}


def state_15dof(rec: BacklashRecord = BACKLASH) -> str:
    """The 15-DOF shift state of the tips, e.g. '2nd_c2_sync1_3rd' (drag operating point, free-vibration model)."""
    from acausal.models.dct_powertrain_15dof import ShiftState
    g = gears_15dof(rec)
    return ShiftState(rec.gear, 1 if rec.gear % 2 else 2, g[1], g[2]).label


def contact_names(plant: str = "4dof", rec: BacklashRecord = BACKLASH, *, meshes: bool = True) -> tuple:
    """The elasto-backlash elements of a plant, (mesh 1, dog 1, mesh 2, dog 2): CONTACTS for '4dof'; for '15dof'
    the held gears' meshes and the synchronisers (mesh<g>.backlash, sync<k>; meshes=False: sync1, sync2)."""
    if plant == "4dof":
        return CONTACTS
    if not meshes:
        return ("sync1", "sync2")
    g = gears_15dof(rec)
    return (f"mesh{g[1]}.backlash", "sync1", f"mesh{g[2]}.backlash", "sync2")


def _speed_factors_15dof(rec: BacklashRecord, tr: Transmission) -> dict:
    """Inertia of dct_powertrain_15dof -> (J [kg m^2], speed / wheel speed) with the powertrain turning rigidly in
    the tips' gear (engaged clutch stuck, the other path carried by its synchroniser)."""
    e, f, c, gb, sy, v = tr.engine, tr.dmf, tr.clutches, tr.gearbox, tr.synchronisers, tr.vehicle
    held = gears_15dof(rec)
    fd = gb.final_drive
    i_e = gb.ratio(rec.gear) * fd
    n = {"engine": (e.J, i_e), "dmf_primary": (f.J_primary, i_e), "dmf_secondary": (f.J_secondary, i_e),
         "clutch_drum": (c.J_drum, i_e), "carrier": (gb.J_differential, 1.0)}
    for p in (1, 2):
        i_in = gb.ratio(held[p]) * fd
        n.update({f"hub{p}": (c.J_hub, i_in), f"pinions{p}": (gb.J_input_odd if p == 1 else gb.J_input_even, i_in),
                  f"sync_hub{p}": (sy.J_hub, fd), f"pinion{p}": (gb.J_output, fd)})
        for g in ((1, 3, 5) if p == 1 else (2, 4, 6)):
            n[f"gear{g}"] = (gb.J_gear, i_in / gb.ratio(g))
    for s in ("l", "r"):
        n.update({f"side_gear_{s}": (gb.J_side_gear, 1.0), f"wheel_hub_{s}": (v.J_wheel_hub, 1.0),
                  f"tyre_{s}": (v.J_tyre, 1.0)})
    n["vehicle"] = (v.J, 1.0)
    return n


def drag_torques_15dof(w_wheel: float, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *,
                       record=None, loads: dict | None = None) -> dict:
    """Torque [N m] the nonlinear drag elements of the 15-DOF model (`powertrain_drag.add_drag(state_15dof,
    linearised=False)`) exert on each inertia at wheel speed w_wheel (the rigid motion of `_speed_factors_15dof`):
    each element's law at its relative speed with the state's mesh loads (`loads`: mesh element -> T_load [N m]
    replacing them), -tau on its body, +tau on its reference body (none for the housing)."""
    from acausal.models import powertrain_drag as pdg
    from acausal.models.params.drag import state_operating_point
    rec_d = _drag_record(record)
    state = state_15dof(rec)
    table = pdg.drag_table(state, record=rec_d, tr=tr)
    _, op = state_operating_point(state, record=rec_d, p=tr)
    loads = {**op, **{k: {"T_load": float(v)} for k, v in (loads or {}).items()}}
    n = _speed_factors_15dof(rec, tr)
    w = {b: f * w_wheel for b, (_, f) in n.items()}
    Q = dict.fromkeys(n, 0.0)
    elements = rec_d.elements()
    for name, row in table.iterrows():
        body = row["component"]
        against = row["against_component"] if isinstance(row["against_component"], str) else None
        tau = float(elements[name].torque(w[body] - (w[against] if against else 0.0), T_oil=rec_d.T_oil,
                                          **loads.get(name, {})))
        Q[body] -= tau
        if against:
            Q[against] += tau
    return Q


def quasi_static_15dof(scenario: str, rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *,
                       drag: bool = True, mesh_loads: str | None = None, mesh_contacts: bool = True) -> dict:
    """The 15-DOF powertrain accelerating (or coasting) uniformly in rec.gear at rec.engine_speed, its clutch stuck,
    the other one open, the pre-selected gear held: the wheel acceleration from the power balance T_e w_e +
    sum(Q_b w_b) - T_road w_wheel = sum(J_b w_b a_b) (Q: `drag_torques_15dof`), then the torque [N m] every
    spring and contact transmits downstream (walked from the engine and from the idle hub to the carrier, each
    body taking J a - Q), at the angle of its flange_b; 'vehicle residual' is the vehicle's torque balance left
    over (0 up to rounding: the walk closes). With mesh_loads='transmitted' (the default with drag) the meshes of
    `transmitted_loads_15dof` are loaded by the torques of the walk itself, sqrt((k_in T)**2 + T_idle**2) with T
    the held gear's mesh torque (mesh_contacts=True: the model has the mesh contacts) or its path's dog-teeth
    torque (False: rigid meshes) and the dog-teeth torque at the final drives, found by fixed-point iteration
    (the loads change the torques by a few tenths of a N m: 1e-10 N m in a few steps); 'mesh_loads' in the
    result: the loads [N m] used ({} for static loads)."""
    _check(scenario, None, drag)
    _check_plant("15dof", scenario)
    if _check_mesh_loads(mesh_loads, drag) != "transmitted":
        return dict(_walk_15dof(scenario, rec, tr, drag, None), mesh_loads={})
    from acausal.models.params.drag import PLACEHOLDER_DRAG
    idle = {s.name: s.T_idle for s in PLACEHOLDER_DRAG.meshes}
    meshes = transmitted_loads_15dof(rec, tr)
    loads, T_prev = None, None
    for _ in range(30):
        qs = _walk_15dof(scenario, rec, tr, drag, loads)
        T_in = {m: qs["T"][m if mesh_contacts and m.startswith("mesh") else f"sync{k}"]
                for m, (k, _) in meshes.items()}
        if T_prev is not None and max(abs(T_in[m] - T_prev[m]) for m in meshes) < 1e-10:
            break
        T_prev = T_in
        loads = {m: math.hypot(k_in * T_in[m], idle[m]) for m, (_, k_in) in meshes.items()}
    else:
        raise ac.ModelError("dct_backlash: the transmitted mesh loads of the quasi-static start did not converge",
                            hint="check the drag record's mesh loads")
    return dict(qs, mesh_loads=loads)


def _walk_15dof(scenario, rec, tr, drag, loads):
    """`quasi_static_15dof` at given mesh loads (None: the state's)."""
    gb, v = tr.gearbox, tr.vehicle
    n = _speed_factors_15dof(rec, tr)
    held = gears_15dof(rec)
    k = 1 if rec.gear % 2 else 2
    idle = 3 - k
    fd = gb.final_drive
    w_e = rec.engine_speed
    w_wheel = w_e / n["engine"][1]
    T_e = tr.engine.mean_torque(w_e, throttles(scenario, rec)[0])
    Q = drag_torques_15dof(w_wheel, rec, tr, loads=loads) if drag else dict.fromkeys(n, 0.0)
    speed = w_wheel * v.tyre_radius
    T_road = v.road_torque(speed)
    J_eq = sum(J * f ** 2 for J, f in n.values())
    alpha = (T_e * n["engine"][1] + sum(Q[b] * f for b, (_, f) in n.items()) - T_road) / J_eq
    acc = {b: f * alpha for b, (_, f) in n.items()}

    def take(T, *bodies):
        return T + sum(Q[b] - n[b][0] * acc[b] for b in bodies)
    T = {}
    T["crankshaft"] = take(T_e, "engine")
    T["dmf_spring"] = take(T["crankshaft"], "dmf_primary")
    T[f"input_shaft{k}"] = take(T["dmf_spring"], "dmf_secondary", "clutch_drum", f"hub{k}")
    T[f"input_shaft{idle}"] = take(0.0, f"hub{idle}")
    for p in (1, 2):
        r = gb.ratio(held[p])
        free = [g for g in ((1, 3, 5) if p == 1 else (2, 4, 6)) if g != held[p]]
        at_pinions = take(T[f"input_shaft{p}"], f"pinions{p}")
        at_pinions += sum((Q[f"gear{g}"] - n[f"gear{g}"][0] * acc[f"gear{g}"]) / gb.ratio(g) for g in free)
        T[f"mesh{held[p]}"] = at_pinions * r                 # at the held gear's angle
        T[f"sync{p}"] = take(T[f"mesh{held[p]}"], f"gear{held[p]}")
        T[f"output_shaft{p}"] = take(T[f"sync{p}"], f"sync_hub{p}")
        T[f"final_drive{p}"] = take(T[f"output_shaft{p}"], f"pinion{p}")
    T_side = take(fd * (T["final_drive1"] + T["final_drive2"]), "carrier") / 2
    for s in ("l", "r"):
        T[f"half_shaft_{s}"] = take(T_side, f"side_gear_{s}")
        T[f"tyre_sidewall_{s}"] = take(T[f"half_shaft_{s}"], f"wheel_hub_{s}")
        T[f"tyre_slip_{s}"] = take(T[f"tyre_sidewall_{s}"], f"tyre_{s}")
    residual = take(T["tyre_slip_l"] + T["tyre_slip_r"] - T_road, "vehicle")
    return dict(T=T, T_engine=T_e, alpha=alpha, w_engine=w_e, w_wheel=w_wheel, v=speed, engaged=k, held=held,
                speeds={b: f * w_wheel for b, (_, f) in n.items()}, drag=Q, vehicle_residual=residual)


def _contacts_15dof(backlash: float, scenario: str, rec: BacklashRecord, tr: Transmission, drag: bool,
                    meshes: bool = True, mesh_loads: str | None = None) -> dict:
    """The `add_plant(backlash=...)` option of the tips: per path the held gear, its mesh (record stiffness and
    damping at the gear's angle) and dog teeth (the plant's synchroniser spring), each backlash scaled by
    `backlash` and with phi_rel0 = flank b / 2 (flank: sign of the quasi-static torque it carries); meshes=False:
    the rigid meshes."""
    T = quasi_static_15dof(scenario, rec, tr, drag=drag, mesh_loads=mesh_loads, mesh_contacts=meshes)["T"]
    out = {}
    for p, g in gears_15dof(rec).items():
        bm, bd = backlash * rec.b_mesh(g, tr), backlash * rec.b_dog
        sm, sd = (1 if T[f"mesh{g}"] >= 0 else -1), (1 if T[f"sync{p}"] >= 0 else -1)
        out[p] = {"gear": g, "dog": {"b": bd, "phi_rel0": sd * bd / 2},
                  "mesh": {"c": rec.c_mesh(g, tr), "d": rec.d_mesh, "b": bm, "phi_rel0": sm * bm / 2}
                  if meshes else None}
    return out


def initial_state_15dof(scenario: str = "tip_in", *, backlash: float | None = 1.0, drag: bool = True,
                        rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, meshes: bool = True,
                        mesh_loads: str | None = None) -> dict:
    """x0 of `model(plant='15dof')`: the quasi-static state of `quasi_static_15dof` (every spring and contact at
    phi_rel = -T / c, which with phi_rel0 = flank b / 2 is the loaded flank whatever b; no relative motion),
    and the engine and vehicle speeds of the rigid motion (which fix the remaining states)."""
    qs = quasi_static_15dof(scenario, rec, tr, drag=drag, mesh_loads=mesh_loads,
                            mesh_contacts=backlash is not None and meshes)
    T, w = qs["T"], qs["speeds"]
    x0 = {}
    for name, stiff in _springs_15dof(tr).items():
        x0[f"{name}.phi_rel"] = -T[name] / stiff
        x0[f"{name}.w_rel"] = 0.0
    if backlash is not None and meshes:
        for g in qs["held"].values():
            x0[f"mesh{g}.backlash.phi_rel"] = -T[f"mesh{g}"] / rec.c_mesh(g, tr)
            x0[f"mesh{g}.backlash.w_rel"] = 0.0
    x0.update({"engine.w": w["engine"], "vehicle.w": w["vehicle"]})
    return x0


def _spring_sync(held, sy, dogs=None):
    """The free-vibration model's synchroniser (a SpringDamper sync<k> with the record's c, d), as `couple`; with
    `dogs` (path -> the dog-teeth values of `_contacts_15dof`) the dog teeth instead (ElastoBacklash of the same
    c, d and the given b, phi_rel0); both with their transmitted torque as an output."""
    def couple(m, k, gears, sync_hub):
        if dogs is None:
            s = m.add(TransmittingSpringDamper(f"sync{k}", c=sy.c, d=sy.d))
        else:
            s = m.add(TransmittingElastoBacklash(f"sync{k}", c=sy.c, d=sy.d, **dogs[k]))
        m.connect(gears[held[k]].flange_b, s.flange_a)
        m.connect(s.flange_b, sync_hub.flange_a)
    return couple


def model_15dof(*, scenario: str = "tip_in", backlash: float | None = 1.0, drag: bool = True,
                rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, meshes: bool = True,
                mesh_loads: str | None = None, name: str | None = None) -> ac.Model:
    """`model(plant='15dof')`: the 15-DOF powertrain with the tips' throttle (see `model`)."""
    from acausal.models.dct_powertrain_15dof import add_plant
    from acausal.models.dct_shift_15dof import RoadLoad
    _check(scenario, backlash, drag)
    _check_plant("15dof", scenario, meshes)
    mesh_loads = _check_mesh_loads(mesh_loads, drag)
    tag = (("plain" if backlash is None else f"b{backlash:g}") + ("" if drag else "_nodrag")
           + ("" if meshes else "_dog") + ("_static" if mesh_loads == "static" else ""))
    m = ac.Model(name or f"dct_backlash15_{scenario}_{tag}")
    eng = dataclasses.replace(tr.engine, harmonic_orders=(), harmonic_amplitudes=(), harmonic_phases=())
    u0, u1 = throttles(scenario, rec)
    ramp = m.add(CosineRamp("throttle", u0=u0, u1=u1, t0=rec.t_tip, duration=rec.tip_duration))
    source = m.add(engine_from_record("engine_source", eng, tau_reduction=0.0))
    m.connect(ramp.y, source.throttle)
    k = 1 if rec.gear % 2 else 2
    held = gears_15dof(rec)
    if backlash is None:
        parts = add_plant(m, tr, source.flange, couple=_spring_sync(held, tr.synchronisers),
                          clutch_forces={k: 1.0, 3 - k: 0.0})
    else:
        contacts = _contacts_15dof(backlash, scenario, rec, tr, drag, meshes, mesh_loads)
        parts = add_plant(m, tr, source.flange, clutch_forces={k: 1.0, 3 - k: 0.0},
                          couple=_spring_sync(held, tr.synchronisers, {p: c["dog"] for p, c in contacts.items()}),
                          backlash={p: dict(c, dog=None, mesh=None if c["mesh"] is None else
                                            dict(c["mesh"], component=TransmittingBacklashGear))
                                    for p, c in contacts.items()})
    v = tr.vehicle
    road = m.add(RoadLoad("road_load", mass=v.mass, tyre_radius=v.tyre_radius, C_r=v.C_r, C_d=v.C_d,
                          A_front=v.A_front, rho_air=v.rho_air, g=v.g, grade=v.grade))
    m.connect(parts["vehicle"].flange_b, road.flange)
    if drag:
        from acausal.models.powertrain_drag import add_drag
        signals = None
        if mesh_loads == "transmitted":
            signals = {}
            for n, (p, k_in) in transmitted_loads_15dof(rec, tr).items():
                own = m.components.get(n) if n.startswith("mesh") else None
                src = own if isinstance(own, TransmittingBacklashGear) else m.components[f"sync{p}"]
                signals[n] = (src.tau_transmitted, k_in)
        add_drag(m, state_15dof(rec), linearised=False, tr=tr, load_signals=signals)
    return m


# -- the model ------------------------------------------------------------------------------------------------------
def model(*, scenario: str = "tip_in", backlash: float | None = 1.0, drag: bool = True,
          rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION,
          settings: sc.ShiftSettings = sc.ShiftSettings(), plant: str = "4dof", meshes: bool = True,
          mesh_loads: str | None = None, name: str | None = None) -> ac.Model:
    """The DCT powertrain with gear-mesh and dog-tooth backlash: lumped (plant='4dof') or 15-DOF.

    Parameters
    ----------
    scenario : str
        'tip_in', 'tip_out' (fixed gear rec.gear, throttle ramp of dct_physics.md 8.2) or 'shift' (3-4 power-on
        upshift with the chapter-9 controller).
    backlash : float or None
        Scale of the record's mesh and dog-tooth backlash (1 nominal, 0 contact springs without gaps); None: the
        plain model with the rigid gearbox of `dct_powertrain_4dof.add_gearbox`. The b of every element stays a
        runtime parameter (path1.b, path2.b, dog1.b, dog2.b; with phi_rel0 = flank b / 2, `backlash_params`).
    drag : bool
        Include the drag elements of the drag record (`acausal.models.params.drag.PLACEHOLDER_DRAG`, as
        `dct_shift_control`; default True): `add_backlash_drag` on the gearbox with backlash,
        `dct_powertrain_4dof.add_drag_elements` on the rigid one. False: no drag.
    rec : BacklashRecord
        Contact stiffness, backlash and the tip profile (PLACEHOLDER, models/params/backlash.py).
    tr : Transmission
        The transmission record (PLACEHOLDER).
    settings : dct_shift_control.ShiftSettings
        Controller settings of the shift scenario.
    plant : str
        '4dof' (default): the lumped plant of dct_shift_control with the gearbox of `add_backlash_gearbox`.
        '15dof': the 15-DOF powertrain of `dct_powertrain_15dof.add_plant` in the state `state_15dof` (rec.gear
        on its clutch, the next gear held by the other synchroniser), with `add_plant(backlash=...)`: the held
        gears' meshes as BacklashGear (record mesh stiffness and damping at the gear angle) and the
        synchronisers' dog teeth as ElastoBacklash (the plant's synchroniser spring, record dog backlash);
        the road load of dct_shift_15dof; drag: the nonlinear elements of `powertrain_drag.add_drag` (mesh
        loads: `mesh_loads`). backlash=None: the rigid meshes and the synchroniser springs of the
        free-vibration model. Tips only (scenario 'shift' raises). Runtime parameters mesh<g>.b, sync<k>.b
        and their phi_rel0 (`backlash_params(..., plant='15dof')`).
    meshes : bool
        plant='15dof' only: False keeps the plant's rigid meshes (dog-tooth backlash only; with backlash=0 the
        model is then the plain one, equation for equation). Default True.
    mesh_loads : str, optional
        plant='15dof' with drag=True only. 'transmitted' (the default there): the two held gears' meshes and
        both final drives are `GearMeshFrictionTransmitted` elements loaded by the torque they transmit
        (`transmitted_loads_15dof`: the keys of `dct_shift_15dof.transmitted_meshes` for the held gears): a
        gear mesh by its own contact torque (`TransmittingBacklashGear.tau_transmitted`, times 1/ratio; the
        rigid meshes: the path's dog-teeth torque), a final drive by its path's dog-teeth torque
        (`TransmittingElastoBacklash.tau_transmitted`), floored at the mesh's idle torque, so the loads follow
        the tip, reverse with the flank and fall to the idle torque while a contact is in its gap; the
        quasi-static start is iterated to its own loads.
        'static': the state's constant loads (`state_operating_point` at the record's 50 N m engine torque:
        the engaged gear's mesh and final drive), the behaviour before.
    name : str, optional
    """
    _check(scenario, backlash, drag)
    _check_plant(plant, scenario, meshes)
    _check_mesh_loads(mesh_loads, drag, plant)
    if plant == "15dof":
        return model_15dof(scenario=scenario, backlash=backlash, drag=drag, rec=rec, tr=tr, meshes=meshes,
                           mesh_loads=mesh_loads, name=name)
    tag = ("plain" if backlash is None else f"b{backlash:g}") + ("" if drag else "_nodrag")
    name = name or f"dct_backlash_{scenario}_{tag}"
    p = plant_params(scenario, rec, tr)
    contacts = None if backlash is None else path_contacts(p, rec, tr, backlash=backlash,
                                                           flanks=flanks(scenario, rec, tr, drag=drag))
    if scenario == "shift":
        if contacts is None:
            return sc.model(shift=SHIFT, settings=settings, tr=tr, drag=drag, name=name)
        m = sc.model(shift=SHIFT, settings=settings, tr=tr, drag=False, gearbox=shift_gearbox(contacts), name=name)
        if drag:
            add_backlash_drag(m, p, tr)
        return m
    m = ac.Model(name)
    eng = dataclasses.replace(tr.engine, harmonic_orders=(), harmonic_amplitudes=(), harmonic_phases=())
    u0, u1 = throttles(scenario, rec)
    ramp = m.add(CosineRamp("throttle", u0=u0, u1=u1, t0=rec.t_tip, duration=rec.tip_duration))
    source = m.add(engine_from_record("engine_source", eng, tau_reduction=0.0))
    k = engaged_clutch(scenario, rec)
    sc.add_plant(m, p, tr, source, gearbox=None if contacts is None else shift_gearbox(contacts),
                 clutch_inputs={k: 1.0, 3 - k: 0.0})
    m.connect(ramp.y, source.throttle)
    if drag:
        if contacts is None:
            add_drag_elements(m, p, tr)
        else:
            add_backlash_drag(m, p, tr)
    return m


def t_end_of(scenario: str, rec: BacklashRecord = BACKLASH, settings: sc.ShiftSettings = sc.ShiftSettings()) -> float:
    return sc.t_end_of(settings) if scenario == "shift" else rec.t_end


SOLVER = dict(rtol=1e-6, method="RK45", max_step=1e-3)
"""Solver settings of every run of the 4-DOF plant (explicit RK45: the contacts' local modes at a few kHz set its
steps)."""

SOLVER_15DOF = dict(rtol=1e-6, method="RK45", max_step=1e-3)
"""Solver settings of the 15-DOF plant (chosen by measurement, benchmarks/backlash_15dof.py)."""


def solver_of(plant: str = "4dof") -> dict:
    """A copy of the solver settings of a plant's runs."""
    return dict(SOLVER_15DOF if plant == "15dof" else SOLVER)

RUN = dict(t_end=t_end_of("tip_in"), x0=initial_state("tip_in"), **SOLVER,
           plot=[["engine.w", "hub2.w", "idler2.w"], ["path2.backlash.tau", "dog2.tau", "path1.backlash.tau"],
                 ["driveline.tau"], ["throttle.y"], ["vehicle.a"]])
"""The default scenario (tip-in in 2nd gear, nominal backlash) for `acausal run acausal.models.dct_backlash`."""


def simulate(scenario: str = "tip_in", *, backlash: float | None = 1.0, drag: bool = True,
             rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION,
             settings: sc.ShiftSettings = sc.ShiftSettings(), params=None, plant: str = "4dof", meshes: bool = True,
             mesh_loads: str | None = None, **kw):
    """Compile (cached) and simulate one scenario from its quasi-static state; returns the result (solver
    settings `solver_of(plant)`, overridden by kw)."""
    cm = ac.compile_model(model(scenario=scenario, backlash=backlash, drag=drag, rec=rec, tr=tr,
                                settings=settings, plant=plant, meshes=meshes, mesh_loads=mesh_loads))
    run = solver_of(plant)
    run.update(kw)
    t_end = run.pop("t_end", t_end_of(scenario, rec, settings))
    return ac.simulate(cm, t_end, x0=initial_state(scenario, backlash=backlash, drag=drag, rec=rec, tr=tr,
                                                   plant=plant, meshes=meshes, mesh_loads=mesh_loads),
                       params=params,
                       **run)


def backlash_params(scale: float, scenario: str = "tip_in", rec: BacklashRecord = BACKLASH,
                    tr: Transmission = TRANSMISSION, *, drag: bool = True, plant: str = "4dof",
                    meshes: bool = True, mesh_loads: str | None = None) -> dict:
    """Runtime parameters that set the backlash of a compiled `model(scenario, backlash=..., drag=drag,
    plant=plant)` to `scale` x the record's (b and the matching phi_rel0 of the four elements; the initial
    state stays valid)."""
    _check(scenario, scale, drag)
    _check_plant(plant, scenario, meshes)
    if plant == "15dof":
        out = {}
        for k, c in _contacts_15dof(scale, scenario, rec, tr, drag, meshes, mesh_loads).items():
            if meshes:
                out.update({f"mesh{c['gear']}.{n}": c["mesh"][n] for n in ("b", "phi_rel0")})
            out.update({f"sync{k}.{n}": c["dog"][n] for n in ("b", "phi_rel0")})
        return out
    p = plant_params(scenario, rec, tr)
    con = path_contacts(p, rec, tr, backlash=scale, flanks=flanks(scenario, rec, tr, drag=drag))
    out = {}
    for k, c in con.items():
        out.update({f"path{k}.b": c.b_mesh, f"path{k}.phi_rel0": c.flank * c.b_mesh / 2,
                    f"dog{k}.b": c.b_dog, f"dog{k}.phi_rel0": c.flank * c.b_dog / 2})
    return out


def drag_names(record=None) -> list:
    """Names of every drag element of the record as the model names them ('drag_<element>'); a model holds
    those of `drag_elements` for its gears."""
    from acausal.models.powertrain_drag import PREFIX
    return [PREFIX + n for n in _drag_record(record).specs()]


# -- contacts, clunk, shuffle, energy -------------------------------------------------------------------------------
CONTACTS = ("path1.backlash", "dog1", "path2.backlash", "dog2")
"""The four elasto-backlash elements (mesh and dog teeth of path 1 and path 2) of the 4-DOF plant
(`contact_names('15dof')`: those of the 15-DOF plant)."""


def _contacts_of(res) -> tuple:
    """The contact elements of a run's plant (the record's gear of a 15-DOF run read from its held gears)."""
    if plant_of(res) == "4dof":
        return CONTACTS
    held = [g for g in range(1, 7) if f"mesh{g}.c" in res.params]
    if len(held) == 2:
        g = {1 if x % 2 else 2: x for x in held}
        return (f"mesh{g[1]}.backlash", "sync1", f"mesh{g[2]}.backlash", "sync2")
    return ("sync1", "sync2") if "sync1.b" in res.params else contact_names("15dof")


def _param_prefix(element: str) -> str:
    return element.split(".")[0]                  # path2.backlash: the composite path2 holds b and phi_rel0


def contact_state(res, element: str) -> np.ndarray:
    """Contact of an element over res.t: +1 on the drive flank (D < -b/2, it pushes the output forward), -1 on
    the coast flank (D > b/2), 0 in the gap; D = phi_rel - phi_rel0 (b, phi_rel0 from the run's parameters).
    With b = 0 the element never leaves contact (plain spring): the sign of D, and +1 at D = 0.

    A contact change is a state event of the element's relations D > b/2, D < -b/2 (located by the solver;
    ElastoBacklash has no modes, so it is not listed in res.events): the result holds its instant twice, both
    samples at |D| = b/2. The first of them takes the state before, the second the state after, so that every
    change of the state happens at the located instant."""
    pre = _param_prefix(element)
    b, off = res.params[f"{pre}.b"], res.params[f"{pre}.phi_rel0"]
    D = res[f"{element}.phi_rel"] - off
    if b <= 0:
        return np.where(D > 0, -1, 1)
    s = np.where(D < -b / 2, 1, np.where(D > b / 2, -1, 0))
    on_edge = np.abs(np.abs(D) - b / 2) <= 1e-9 * b
    n = len(s)
    for i in np.flatnonzero((np.diff(res.t) == 0) & on_edge[:-1] & on_edge[1:]):
        if i > 0:
            s[i] = s[i - 1]
        if i + 2 < n:
            s[i + 1] = s[i + 2]
    return s


@dataclasses.dataclass(frozen=True)
class ContactEvents:
    """Contact changes of one element: times [s] of losses (flank -> gap), regains (gap -> flank) and the flank
    (+1 drive / -1 coast) regained at each; flank changes counts regains on the other flank than the one left
    (with b = 0: sign changes of the deflection)."""

    losses: tuple
    regains: tuple
    regained_flank: tuple
    flank_changes: int


def contact_events(res, element: str, t_from: float = 0.0) -> ContactEvents:
    """Losses and regains of contact of `element` after t_from, at the located instants of the crossings of
    D = +-b/2 (`contact_state`; the result holds each event instant twice, so a crossing is a change between the
    two samples of one instant)."""
    s = contact_state(res, element)
    keep = res.t >= t_from
    tt, s = res.t[keep], s[keep]
    change = np.flatnonzero(s[1:] != s[:-1]) + 1
    losses, regains, flank, last, changes = [], [], [], None, 0
    for i in change:
        if s[i] == 0:
            losses.append(float(tt[i]))
            last = s[i - 1]
        else:
            if s[i - 1] == 0:
                regains.append(float(tt[i]))
                flank.append(int(s[i]))
            if (s[i - 1] != 0 and s[i - 1] != s[i]) or (last is not None and s[i] != last):
                changes += 1
            last = s[i]
    return ContactEvents(tuple(losses), tuple(regains), tuple(flank), changes)


def plant_of(res) -> str:
    """'15dof' for a run of `model(plant='15dof')` (it has the 15-DOF half shafts), else '4dof'."""
    return "15dof" if "half_shaft_l.c" in res.params else "4dof"


def driveline_torque(res) -> np.ndarray:
    """Torque of the driveline to the wheels [N m] (drive negative, the flange_b convention): the driveline spring
    of the 4-DOF plant, the sum of the two half shafts of the 15-DOF plant."""
    if plant_of(res) == "15dof":
        return res["half_shaft_l.tau"] + res["half_shaft_r.tau"]
    return res["driveline.tau"]


def contact_torque(res, element: str) -> np.ndarray:
    """Torque of a contact element [N m] (drive negative, the flange_b convention); in the plain model, whose
    gearbox is rigid, the torque the ideal path gear passes to the output (mesh and dog alike; 15-DOF: the
    rigid mesh's output torque, the synchroniser spring's torque)."""
    try:
        return res[f"{element}.tau"]
    except KeyError:
        if plant_of(res) == "15dof":
            return res[f"{element.split('.')[0]}.flange_b.tau"]
        return res[f"path{element[-1] if element.startswith('dog') else element[4]}.flange_b.tau"]


def landing(res, element: str, t_from: float = 0.0):
    """First instant after t_from at which `element` is loaded on the other flank than at t_from (the end of the
    traverse of the gap: the impact), or None."""
    s = contact_state(res, element)
    keep = np.flatnonzero(res.t >= t_from)
    start = s[keep[0]]
    other = np.flatnonzero((s[keep] != 0) & (s[keep] != start))
    return float(res.t[keep[other[0]]]) if len(other) else None


def impact_torque(res, element: str, t_from: float = 0.0, window: float = 0.02):
    """Impact torque of `element` [N m]: the peak |torque| over `window` seconds from its landing on the new
    flank (`landing`), the clunk of the traverse; None without a flank change."""
    t_land = landing(res, element, t_from)
    if t_land is None:
        return None
    keep = (res.t >= t_land) & (res.t <= t_land + window)
    return float(np.max(np.abs(contact_torque(res, element)[keep])))


def traverse_time(res, element: str, t_from: float = 0.0):
    """Time [s] from the first contact loss after t_from to the landing on the other flank (the traverse of the
    gap, with any bounces on the old flank), or None."""
    t_land = landing(res, element, t_from)
    before = [x for x in contact_events(res, element, t_from).losses if t_land is not None and x < t_land]
    return t_land - before[0] if before else None


def _rate(tt, y):
    """dy/dt between distinct samples (event instants appear twice)."""
    dt = np.diff(tt)
    ok = dt > 1e-12
    return np.diff(y)[ok] / dt[ok], tt[1:][ok]


def clunk(res, t_from: float) -> dict:
    """Impact and clunk measures after t_from: the peak |torque| of each contact element [N m] and the largest
    of them at the engaged path after its first regain, the peak |driveline torque| and its peak rate |dT/dt|
    [N m/s] (half shafts and tyre sidewalls, the clunk a passenger hears and feels)."""
    keep = res.t >= t_from
    tt = res.t[keep]
    out = {f"peak {e}": float(np.max(np.abs(contact_torque(res, e)[keep]))) for e in _contacts_of(res)}
    tau = driveline_torque(res)[keep]
    rate, _ = _rate(tt, tau)
    out["peak driveline"] = float(np.max(np.abs(tau)))
    out["peak driveline rate"] = float(np.max(np.abs(rate)))
    return out


def _damped_fit(tt, y):
    """Least-squares fit y = c0 + c1 t + A exp(-s t) sin(w t + phi); (f [Hz], zeta, amplitude) or Nones."""
    from scipy.optimize import curve_fit
    x = tt - tt[0]
    yd = y - np.polyval(np.polyfit(x, y, 1), x)
    zc = np.flatnonzero(np.sign(yd[1:]) != np.sign(yd[:-1]))
    if len(zc) < 4:
        return None, None, None
    f0 = (len(zc) - 1) / (2 * (x[zc[-1]] - x[zc[0]]))

    def g(x, c0, c1, A, s, w, ph):
        return c0 + c1 * x + A * np.exp(-s * x) * np.sin(w * x + ph)
    best = None
    for ph in (0.0, np.pi / 2, np.pi, 3 * np.pi / 2):
        try:
            par, _ = curve_fit(g, x, y, p0=[y[-1], 0.0, np.max(np.abs(yd)), 1.0, 2 * np.pi * f0, ph], maxfev=20000)
        except RuntimeError:
            continue
        err = float(np.sum((g(x, *par) - y) ** 2))
        if best is None or err < best[0]:
            best = (err, par)
    if best is None:
        return None, None, None
    _, (c0, c1, A, s, w, ph) = best
    w = abs(w)
    return w / (2 * np.pi), s / math.hypot(s, w), abs(A)


def shuffle(res, t_from: float, signal: str | None = None) -> dict:
    """Shuffle (the first driveline mode) after t_from: frequency [Hz], damping ratio and amplitude of a damped
    sine fitted to `signal` (default: `driveline_torque`) plus a linear trend, resampled uniformly."""
    keep = res.t >= t_from
    tt, y = res.t[keep], (driveline_torque(res) if signal is None else res[signal])[keep]
    u, idx = np.unique(tt, return_index=True)
    grid = np.linspace(u[0], u[-1], 2000)
    f, zeta, amp = _damped_fit(grid, np.interp(grid, u, y[idx]))
    return {"frequency": f, "damping ratio": zeta, "amplitude": amp}


def closed_form_shuffle(scenario: str = "tip_in", rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION,
                        *, contacts: bool = True) -> float:
    """Lowest natural frequency [Hz] of the lumped driveline in the start gear with its clutch stuck, undamped,
    from the record: the chain engine -(DMF)- drum + engaged hub [-(mesh)- idler -(dog)-] output + idle path
    -(half shafts, sidewalls)- wheels -(tyre slip)- body, in the output-shaft coordinate (omega^2 = eigenvalues of
    M^-1 K of the tridiagonal chain). contacts=False: the rigid gearbox (mesh and dog in contact are in series
    with the driveline; the idle path rides with the output)."""
    qs = quasi_static(scenario, rec, tr)
    p, k = qs["p"], qs["engaged"]
    v, gb = tr.vehicle, tr.gearbox
    r = p.ratio1 if k == 1 else p.ratio2
    fd = p.final_drive
    J_hub = (p.J_hub1 if k == 1 else p.J_hub2) - gb.J_gear / r ** 2
    J_idle_path = (p.J_hub2 if k == 1 else p.J_hub1) * (p.ratio2 if k == 1 else p.ratio1) ** 2
    J_out = p.J_output + J_idle_path
    masses = [p.J_engine * r ** 2, (p.J_drum + J_hub) * r ** 2]
    springs = [p.c_dmf * r ** 2]
    if contacts:
        g = p.gears[k - 1]
        masses += [gb.J_gear, J_out]
        springs += [rec.c_mesh(g, tr), rec.c_dog]
    else:
        masses[-1] += gb.J_gear + J_out
    masses += [2 * (v.J_wheel_hub + v.J_tyre) / fd ** 2, v.J / fd ** 2]
    springs += [p.c_driveline / fd ** 2, 2 * v.c_tyre / fd ** 2]
    n = len(masses)
    K = np.zeros((n, n))
    for i, c in enumerate(springs):
        K[i:i + 2, i:i + 2] += c * np.array([[1, -1], [-1, 1]])
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag(masses), K)).real)
    return float(np.sqrt(lam[1]) / (2 * np.pi))        # lam[0] = 0: the rigid-body mode


def free_vibration_shuffle(rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION) -> float:
    """Lowest natural frequency [Hz] of the 15-DOF free-vibration model of the tips' state (`state_15dof`:
    `dct_powertrain_15dof.model(state, drag=False)`, rigid meshes and synchroniser springs, its clutch modes),
    linearised: the shuffle the 15-DOF runs should show (the damped frequency of its lowest oscillatory
    eigenvalue pair)."""
    from acausal.models import dct_powertrain_15dof as d15
    state = state_15dof(rec)
    cm = ac.compile_model(d15.model(state=state, tr=tr, drag=False))
    ev = np.linalg.eigvals(ac.linearize(cm, modes=d15.modes_of(state)).A)
    return float(np.min(np.abs(ev[ev.imag > 1e-6]))) / (2 * math.pi)


def energy_balance(res, scenario: str, *, backlash: float | None, rec: BacklashRecord = BACKLASH,
                   tr: Transmission = TRANSMISSION) -> dict:
    """Engine work, stored-energy change and dissipation of a run [J], from the record's inertias and springs:
    kinetic energy of every inertia and the body, spring energy of DMF, driveline, tyres and of the contacts
    c/2 (|D| - b/2)^2 beyond the gap; dissipation of the clutches, dampers, vehicle and contacts, and of the drag
    elements in the run (their loss_power; 'drag' in the result). A 15-DOF run: `energy_balance_15dof`."""
    if plant_of(res) == "15dof":
        return energy_balance_15dof(res, backlash=backlash, rec=rec, tr=tr)
    p = plant_params(scenario, rec, tr)
    v, gb = tr.vehicle, tr.gearbox

    def integral(y):
        return float(np.sum(np.diff(res.t) * 0.5 * (y[1:] + y[:-1])))
    J = {"engine": p.J_engine, "clutch_drum": p.J_drum, "output": p.J_output,
         "wheels": 2 * (v.J_wheel_hub + v.J_tyre)}
    if backlash is None:
        J.update({"hub1": p.J_hub1, "hub2": p.J_hub2})
    else:
        J.update({"hub1": p.J_hub1 - gb.J_gear / p.ratio1 ** 2, "hub2": p.J_hub2 - gb.J_gear / p.ratio2 ** 2,
                  "idler1": gb.J_gear, "idler2": gb.J_gear})
    stored = sum(0.5 * j * res[f"{n}.w"] ** 2 for n, j in J.items()) + res["vehicle.kinetic_energy"]
    stored = stored + res["vehicle.potential_energy"] + 0.5 * p.c_dmf * res["dmf.phi_rel"] ** 2
    stored = stored + 0.5 * p.c_driveline * res["driveline.phi_rel"] ** 2 + v.c_tyre * res["vehicle.phi_tyre"] ** 2
    loss = sum(res[f"{n}.loss_power"] for n in ("clutch1", "clutch2", "dmf", "driveline", "vehicle"))
    if backlash is not None:
        for e in CONTACTS:
            pre = _param_prefix(e)
            b, c = res.params[f"{pre}.b"], res.params[f"{pre}.c"]
            D = res[f"{e}.phi_rel"] - res.params[f"{pre}.phi_rel0"]
            stored = stored + 0.5 * c * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
            loss = loss + res[f"{e}.loss_power"]
    drag = [f"{n}.loss_power" for n in drag_names() if f"{n}.loss_power" in res]
    drag_loss = integral(sum(res[n] for n in drag)) if drag else 0.0
    work = integral(res["engine_source.power"])
    ds = float(stored[-1] - stored[0])
    lost = integral(loss) + drag_loss
    return dict(work=work, stored=ds, dissipated=lost, drag=drag_loss, residual=work - ds - lost)


def _springs_15dof(tr: Transmission = TRANSMISSION) -> dict:
    """Spring-damper of the 15-DOF plant -> stiffness [N m/rad] (transmission record); sync1/2 the synchronisers'
    (a SpringDamper in the plain model, the dog-tooth ElastoBacklash with backlash)."""
    e, f, gb, sy, v = tr.engine, tr.dmf, tr.gearbox, tr.synchronisers, tr.vehicle
    c = {"crankshaft": e.c_crankshaft, "dmf_spring": f.c, "input_shaft1": gb.c_input_shaft,
         "input_shaft2": gb.c_input_shaft, "output_shaft1": gb.c_output_shaft, "output_shaft2": gb.c_output_shaft,
         "sync1": sy.c, "sync2": sy.c}
    for s in ("l", "r"):
        c.update({f"half_shaft_{s}": gb.c_half_shaft, f"tyre_sidewall_{s}": v.c_tyre_sidewall,
                  f"tyre_slip_{s}": v.c_tyre})
    return c


def energy_balance_15dof(res, *, backlash: float | None, rec: BacklashRecord = BACKLASH,
                         tr: Transmission = TRANSMISSION) -> dict:
    """Energy balance of a 15-DOF run [J] from the transmission record: kinetic energy of every inertia,
    spring energy c/2 phi_rel^2 of its shafts, DMF, tyres (and synchronisers without backlash), contact energy
    c/2 (|D| - b/2)^2 of the meshes and dog teeth beyond their gap (b, c, phi_rel0 of the run); dissipation:
    loss_power of the springs, contacts, clutches, road load and the drag elements ('drag'); potential: the road
    load's work on a grade. residual = work - stored - dissipated - potential."""
    def integral(y):
        return float(np.sum(np.diff(res.t) * 0.5 * (y[1:] + y[:-1])))
    J = {b: j for b, (j, _) in _speed_factors_15dof(rec, tr).items()}
    stored = sum(0.5 * j * res[f"{n}.w"] ** 2 for n, j in J.items())
    springs = _springs_15dof(tr)
    contacts = _contacts_of(res) if backlash is not None else ()
    for n, c in springs.items():
        if n not in contacts:
            stored = stored + 0.5 * c * res[f"{n}.phi_rel"] ** 2
    loss = sum(res[f"{n}.loss_power"] for n in (*springs, "clutch1", "clutch2", "road_load"))
    for e in contacts:
        if e in springs:
            loss = loss - res[f"{e}.loss_power"]          # counted below with the contacts
        pre = _param_prefix(e)
        b, c = res.params[f"{pre}.b"], res.params[f"{pre}.c"]
        D = res[f"{e}.phi_rel"] - res.params[f"{pre}.phi_rel0"]
        stored = stored + 0.5 * c * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
        loss = loss + res[f"{e}.loss_power"]
    drag = [f"{n}.loss_power" for n in drag_names() if f"{n}.loss_power" in res]
    drag_loss = integral(sum(res[n] for n in drag)) if drag else 0.0
    work = integral(res["engine_source.power"])
    ds = float(stored[-1] - stored[0])
    lost = integral(loss) + drag_loss
    potential = integral(res["road_load.potential_power"])
    return dict(work=work, stored=ds, dissipated=lost, drag=drag_loss, potential=potential,
                residual=work - ds - lost - potential)


def mesh_friction_energy(res) -> float:
    """Energy [J] the mesh friction took over a run: the loss integrals of the drag record's gear meshes and final
    drives in the run (`drag_mesh<g>`, `drag_final_drive<k>`)."""
    from acausal.models.params.drag import PLACEHOLDER_DRAG
    names = [f"drag_{s.name}.loss_power" for s in PLACEHOLDER_DRAG.meshes]
    return float(sum(np.sum(np.diff(res.t) * 0.5 * (res[n][1:] + res[n][:-1])) for n in names if n in res))


def mesh_load_comparison(scenario: str = "tip_in", *, backlash: float | None = 1.0, rec: BacklashRecord = BACKLASH,
                         tr: Transmission = TRANSMISSION, **kw) -> dict:
    """A 15-DOF tip run twice, with the transmitted mesh loads and with the state's static ones (`model(plant=
    '15dof', mesh_loads=...)`, `simulate` with kw): label -> (transmitted, static, unit) of the engaged gear's mesh
    load at the start and its peak, the mesh-friction and the whole drag energy, the clunk (peak driveline torque
    rate after the tip), the engaged contacts' impact torques (with backlash) and the energy residual."""
    k, g = (1 if rec.gear % 2 else 2), rec.gear
    runs = {ml: simulate(scenario, backlash=backlash, rec=rec, tr=tr, plant="15dof", mesh_loads=ml, **kw)
            for ml in ("transmitted", "static")}
    rows = {}

    def row(label, f, unit):
        rows[label] = (f(runs["transmitted"]), f(runs["static"]), unit)
    row(f"load of mesh{g} at the start", lambda r: float(r[f"drag_mesh{g}.T_load"][0]), "N m")
    row(f"peak load of mesh{g}", lambda r: float(np.max(r[f"drag_mesh{g}.T_load"])), "N m")
    row(f"load of final_drive{k} at the start", lambda r: float(r[f"drag_final_drive{k}.T_load"][0]), "N m")
    row("mesh friction energy", mesh_friction_energy, "J")
    row("drag energy (all elements)", lambda r: energy_balance(r, scenario, backlash=backlash, rec=rec, tr=tr)["drag"],
        "J")
    row("clunk: peak driveline torque rate", lambda r: clunk(r, rec.t_tip)["peak driveline rate"], "N m/s")
    if backlash:
        for e in (f"mesh{g}.backlash", f"sync{k}"):
            row(f"impact torque {e}", lambda r, e=e: impact_torque(r, e, rec.t_tip), "N m")
    row("energy residual", lambda r: energy_balance(r, scenario, backlash=backlash, rec=rec, tr=tr)["residual"], "J")
    return rows


# -- the backlash study ----------------------------------------------------------------------------------------------
def _impact_metric(res, element: str, t_from: float) -> float:
    value = impact_torque(res, element, t_from)
    return float("nan") if value is None else value


def _losses_metric(res, element: str, t_from: float) -> float:
    return float(len(contact_events(res, element, t_from).losses))


def _energy_metric(res, scenario: str) -> float:
    return energy_balance(res, scenario, backlash=1.0)["residual"]


def _clunk_metric(res, t_from: float) -> float:
    return clunk(res, t_from)["peak driveline rate"]


def backlash_study(scenario: str = "tip_in", sizes=None, *, drag: bool = True, rec: BacklashRecord = BACKLASH,
                   tr: Transmission = TRANSMISSION, scheduler="serial", metrics: dict | None = None,
                   plant: str = "4dof", mesh_loads: str | None = None, **kw):
    """Impact torque against backlash size: one compiled model (`model(scenario, backlash=1)`), the sizes
    (multiples of the record's backlash, default rec.sizes) as runtime parameters through `ac.sweep`
    (`backlash_params`). Metrics per case: impact torque of each contact (`impact_torque` after the tip or the
    shift command), contact losses, peak driveline torque rate. Returns (SweepResult, DataFrame with a `scale`
    column). `metrics` adds name -> function(result) metrics (module-level functions for worker processes).
    plant: '4dof' or '15dof', mesh_loads: as `model`."""
    import pandas as pd
    sizes = tuple(rec.sizes if sizes is None else sizes)
    for s in sizes:
        _check(scenario, s, drag)
    _check_plant(plant, scenario)
    cm = ac.compile_model(model(scenario=scenario, backlash=1.0, drag=drag, rec=rec, tr=tr, plant=plant,
                                mesh_loads=mesh_loads))
    table = pd.DataFrame([backlash_params(s, scenario, rec, tr, drag=drag, plant=plant, mesh_loads=mesh_loads)
                          for s in sizes])
    t_from = _after(scenario, rec)
    extra, metrics = dict(metrics or {}), {"clunk rate": functools.partial(_clunk_metric, t_from=t_from),
                                           "energy residual": functools.partial(_energy_metric, scenario=scenario)}
    metrics.update(extra)
    for e in contact_names(plant, rec):
        metrics[f"impact {e}"] = functools.partial(_impact_metric, element=e, t_from=t_from)
        metrics[f"losses {e}"] = functools.partial(_losses_metric, element=e, t_from=t_from)
    run = solver_of(plant)
    run.update(kw)
    sw = ac.sweep(cm, table, t_end=run.pop("t_end", t_end_of(scenario, rec)),
                  x0=initial_state(scenario, backlash=1.0, drag=drag, rec=rec, tr=tr, plant=plant,
                                   mesh_loads=mesh_loads), metrics=metrics,
                  scheduler=scheduler, **run)
    df = sw.to_pandas()
    df.insert(0, "scale", [sizes[i] for i in range(len(df))])
    return sw, df


# -- the report ----------------------------------------------------------------------------------------------------
def _after(scenario, rec):
    """Start of the analysis window: the tip, or the start of the shift run (its controller acts before the shift
    command: preparation and the delay-compensation advance)."""
    return 0.0 if scenario == "shift" else rec.t_tip


def _shuffle_start(scenario, rec):
    if scenario == "shift":
        s = sc.ShiftSettings()
        return s.t_shift + s.torque_phase + s.inertia_phase + s.post
    return rec.t_tip + rec.tip_duration + 0.05


def summary(res, scenario: str, *, backlash: float | None, rec: BacklashRecord = BACKLASH,
            tr: Transmission = TRANSMISSION) -> dict:
    """Impact torques, contact changes, clunk, shuffle and the energy balance of one run."""
    t_from = _after(scenario, rec)
    out = {"clunk": clunk(res, t_from), "shuffle": shuffle(res, _shuffle_start(scenario, rec)),
           "energy": energy_balance(res, scenario, backlash=backlash, rec=rec, tr=tr)}
    elements = _contacts_of(res)
    out["impact"] = {e: impact_torque(res, e, t_from) if backlash is not None else None for e in elements}
    out["stats"] = dict(res.stats)
    out["traverse"] = {e: traverse_time(res, e, t_from) if backlash is not None else None for e in elements}
    out["contacts"] = {e: contact_events(res, e, t_from) for e in elements} if backlash is not None else {}
    if scenario == "shift":
        out["quality"] = sc.metrics(res, SHIFT)
    return out


def _fmt(x, f="{:.4g}"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


#: the report tables' last rows (both plants): shuffle, energy balance, solver
_TAIL_ROWS = [("shuffle frequency [Hz]", lambda s: s["shuffle"]["frequency"]),
              ("shuffle damping ratio", lambda s: s["shuffle"]["damping ratio"]),
              ("shuffle amplitude [N m]", lambda s: s["shuffle"]["amplitude"]),
              ("energy: engine work [J]", lambda s: s["energy"]["work"]),
              ("energy: stored change [J]", lambda s: s["energy"]["stored"]),
              ("energy: dissipated [J]", lambda s: s["energy"]["dissipated"]),
              ("energy: of it by the drag elements [J]", lambda s: s["energy"]["drag"]),
              ("energy: residual [J]", lambda s: s["energy"]["residual"]),
              ("solver steps (RK45)", lambda s: s["stats"]["nsteps"]),
              ("simulation wall time, this run [s]", lambda s: s["stats"]["wall_time"])]


def _table_rows(rows, summ, results) -> list:
    """Markdown rows `| label | value per case |` of (label, summary -> value) pairs."""
    return [f"| {lab} | " + " | ".join(v if isinstance(v := fn(summ[c]), str) else _fmt(v) for c in results) + " |"
            for lab, fn in rows]


def report(out: str | Path = "out", scenarios=SCENARIOS, *, rec: BacklashRecord = BACKLASH,
           tr: Transmission = TRANSMISSION, sizes=None, scheduler="serial", plants=PLANTS) -> Path:
    """Simulate every scenario without backlash (the plain model) and with the record's backlash, and the
    backlash study of the tips; write `<out>/dct_backlash.md` with the tables and the plots. `plants`: the
    4-DOF plant's sections and/or the 15-DOF plant's (tips only, `_report_15dof`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from acausal.analysis.shift_quality import markdown_table
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    labels = {(None, True): "no backlash (rigid gearbox)", (1.0, True): "with backlash (nominal)",
              (1.0, False): "with backlash, no drag"}
    text = ["# Gear-mesh and dog-tooth backlash: tip-in, tip-out and a 3-4 upshift", "",
            "PLACEHOLDER DATA: `acausal.models.params.backlash` (mesh stiffness from an ISO 6336 magnitude, dog "
            "teeth from the transmission record, clearances INFERRED; thesis Table 11.1 MISSING) and "
            "`acausal.models.params.transmission`, drag `acausal.models.params.drag` (INFERRED). Generated by "
            "`python -m acausal.models.dct_backlash --scenario all`.", "",
            "Drag: the first two columns include the drag elements of the drag record (open clutch, nested shafts, "
            "bearings, idle meshes, churning; `model(drag=True)`, the default, as dct_shift_control); the third "
            "is the same model with backlash and without drag (`drag=False`).", "",
            f"Nominal backlash at the output-gear angle: mesh {rec.b_mesh(rec.gear, tr) * 1e3:.3g} mrad "
            f"({rec.mesh_clearance * 1e3:g} mm at the pitch circle of gear {rec.gear}), dog teeth "
            f"{rec.b_dog * 1e3:.3g} mrad ({rec.dog_clearance * 1e3:g} mm at {rec.dog_radius * 1e3:g} mm); mesh "
            f"stiffness {rec.c_mesh(rec.gear, tr):.3g} N m/rad, dog teeth {rec.c_dog:.3g} N m/rad.", "",
            f"Tips: gear {rec.gear}, clutch stuck, {rec.engine_speed / sc.RPM:.0f} rpm, throttle "
            f"{rec.throttle_low} <-> {rec.throttle_high} by the raised-cosine ramp of dct_physics.md 8.2 from "
            f"t = {rec.t_tip} s over {rec.tip_duration} s. Impact torque: the peak contact torque over 20 ms "
            "after the contact lands on the new flank; clunk: the peak rate of the driveline (half-shaft) "
            "torque; shuffle: damped sine fitted to the driveline torque after the transient.", ""]
    for scn in scenarios if "4dof" in plants else ():
        _check(scn, 1.0)
        results, summ = {}, {}
        for b, drag in labels:
            res = simulate(scn, backlash=b, drag=drag, rec=rec, tr=tr)
            results[b, drag], summ[b, drag] = res, summary(res, scn, backlash=b, rec=rec, tr=tr)
        f_cf = closed_form_shuffle(scn, rec, tr) if scn != "shift" else None
        text += [f"## {scn}", "", "| | " + " | ".join(labels[c] for c in results) + " |",
                 "|---|" + "---:|" * len(results)]
        rows = [("peak driveline torque [N m]", lambda s: s["clunk"]["peak driveline"]),
                ("clunk: peak driveline torque rate [N m/s]", lambda s: s["clunk"]["peak driveline rate"])]
        for e in CONTACTS:
            rows.append((f"impact torque {e} [N m]", lambda s, e=e: s["impact"][e]))
        for e in CONTACTS:
            rows.append((f"gap traverse time {e} [ms]",
                         lambda s, e=e: None if s["traverse"][e] is None else 1e3 * s["traverse"][e]))
        for e in CONTACTS:
            rows.append((f"contact losses / regains {e}",
                         lambda s, e=e: (f"{len(s['contacts'][e].losses)} / {len(s['contacts'][e].regains)}"
                                         if s["contacts"] else None)))
        rows += _TAIL_ROWS
        text += _table_rows(rows, summ, results)
        text.append("")
        if f_cf is not None:
            text += [f"Closed-form shuffle frequency (undamped lumped chain of the record, gear {rec.gear}, "
                     f"contacts closed): {f_cf:.4g} Hz; rigid gearbox: "
                     f"{closed_form_shuffle(scn, rec, tr, contacts=False):.4g} Hz.", ""]
        if scn == "shift":
            text += ["Shift quality (acausal.analysis.shift_quality):", "",
                     markdown_table({labels[c]: summ[c]["quality"] for c in results}), ""]
        fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
        k = engaged_clutch(scn, rec)
        on = 3 - k if scn == "shift" else k
        for c, res in results.items():
            lab = labels[c]
            axes[0].plot(res.t, res["engine.w"], label=lab)
            axes[1].plot(res.t, -contact_torque(res, f"path{on}.backlash"), label=f"mesh {on}, {lab}")
            axes[1].plot(res.t, -contact_torque(res, f"dog{on}"), "--", label=f"dog {on}, {lab}")
            axes[2].plot(res.t, -contact_torque(res, f"path{3 - on}.backlash"), label=f"mesh {3 - on}, {lab}")
            axes[3].plot(res.t, -res["driveline.tau"], label=lab)
        for ax, lab in zip(axes, ("engine speed [rad/s]", "contact torque, drive +ve [N m]",
                                  "other path's mesh torque [N m]", "driveline torque, drive +ve [N m]")):
            ax.set_ylabel(lab, fontsize=8)
            ax.grid(True)
            ax.legend(fontsize=6)
        axes[-1].set_xlabel("t [s]")
        fig.tight_layout()
        png = out / f"dct_backlash_{scn}.png"
        fig.savefig(png, dpi=90)
        t0 = sc.ShiftSettings().t_shift - 0.05 if scn == "shift" else rec.t_tip
        for ax in axes:
            ax.set_xlim(t0, t0 + (0.6 if scn == "shift" else 0.2))
        fig.savefig(out / f"dct_backlash_{scn}_zoom.png", dpi=90)
        plt.close(fig)
        text += [f"![{scn}]({png.name})", "", f"Zoom on the transient: ![{scn} zoom](dct_backlash_{scn}_zoom.png)",
                 ""]
        if scn != "shift":
            _, df = backlash_study(scn, sizes, rec=rec, tr=tr, scheduler=scheduler)
            cols = [c for c in df.columns if c.startswith("impact")] + ["clunk rate", "energy residual"]
            text += [f"### {scn}: impact torque against backlash size (ac.sweep, one compiled model)", "",
                     "| backlash scale | " + " | ".join(cols) + " | losses (engaged mesh) |",
                     "|---:|" + "---:|" * (len(cols) + 1)]
            for _, row in df.iterrows():
                text.append(f"| {row['scale']:g} | " + " | ".join(_fmt(row[c]) for c in cols)
                            + f" | {_fmt(row[f'losses path{k}.backlash'], '{:.0f}')} |")
            fig, ax = plt.subplots(figsize=(7, 4))
            for c in cols[:-2]:
                ax.plot(df["scale"], df[c], "o-", label=c)
            ax.set_xlabel("backlash / nominal")
            ax.set_ylabel("impact torque [N m]")
            ax.grid(True)
            ax.legend(fontsize=7)
            fig.tight_layout()
            png = out / f"dct_backlash_{scn}_study.png"
            fig.savefig(png, dpi=90)
            plt.close(fig)
            text += ["", f"![{scn} study]({png.name})", ""]
    if "15dof" in plants:
        text += _report_15dof(out, [s for s in scenarios if s != "shift"], rec=rec, tr=tr, sizes=sizes,
                              scheduler=scheduler)
    path = out / "dct_backlash.md"
    path.write_text("\n".join(text), encoding="utf-8")
    return path


def _report_15dof(out: Path, scenarios, *, rec: BacklashRecord, tr: Transmission, sizes, scheduler) -> list:
    """The 15-DOF sections of the report: per tip the plain 15-DOF model and the one with the record's backlash
    (both with drag), their table and plot, the backlash study; the free-vibration shuffle; wall times."""
    import time

    import matplotlib.pyplot as plt
    t_start = time.perf_counter()
    labels = {None: "15-DOF, no backlash (rigid meshes)", 1.0: "15-DOF, with backlash (nominal)"}
    f_fv = free_vibration_shuffle(rec, tr)
    k = 1 if rec.gear % 2 else 2
    names = contact_names("15dof", rec)
    text = ["## The 15-DOF plant: tip-in and tip-out", "",
            f"`model(plant='15dof')`: the 15-DOF powertrain of `dct_powertrain_15dof.add_plant` in state "
            f"{state_15dof(rec)} (gear {rec.gear} on clutch {k}, gear {gears_15dof(rec)[3 - k]} held by the other "
            "synchroniser), with `add_plant(backlash=...)`: the held gears' meshes as BacklashGear (record mesh "
            "stiffness, damping and backlash at the gear's angle), the synchronisers' dog teeth as ElastoBacklash "
            "(the plant's synchroniser spring, record dog backlash); engine map and throttle ramp as above, the "
            "road load of dct_shift_15dof, the drag record's nonlinear elements (`powertrain_drag.add_drag`, "
            "mesh loads `mesh_loads`, default 'transmitted': the held gears' meshes loaded by their contact "
            "torque, the final drives by the dog-teeth torque). Solver: "
            + ", ".join(f"{a}={b}" for a, b in solver_of("15dof").items())
            + " (through the compiled segment kernel; `benchmarks/backlash_15dof.py` compares BDF).", "",
            f"Shuffle of the free-vibration model of {state_15dof(rec)} (`dct_powertrain_15dof.model`, no drag, "
            f"linearised, lowest mode): {f_fv:.4g} Hz.", ""]
    for scn in scenarios:
        results, summ = {}, {}
        for b in labels:
            res = simulate(scn, backlash=b, rec=rec, tr=tr, plant="15dof")
            results[b], summ[b] = res, summary(res, scn, backlash=b, rec=rec, tr=tr)
        text += [f"### {scn}, 15-DOF", "", "| | " + " | ".join(labels[c] for c in results) + " |",
                 "|---|" + "---:|" * len(results)]
        rows = [("peak driveline (half shafts) torque [N m]", lambda s: s["clunk"]["peak driveline"]),
                ("clunk: peak driveline torque rate [N m/s]", lambda s: s["clunk"]["peak driveline rate"])]
        rows += [(f"impact torque {e} [N m]", lambda s, e=e: s["impact"][e]) for e in names]
        rows += [(f"gap traverse time {e} [ms]",
                  lambda s, e=e: None if s["traverse"][e] is None else 1e3 * s["traverse"][e]) for e in names]
        rows += [(f"contact losses / regains {e}",
                  lambda s, e=e: (f"{len(s['contacts'][e].losses)} / {len(s['contacts'][e].regains)}"
                                  if s["contacts"] else None)) for e in names]
        rows += _TAIL_ROWS
        text += _table_rows(rows, summ, results)
        text.append("")
        fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
        g = rec.gear
        for c, res in results.items():
            lab = labels[c]
            axes[0].plot(res.t, res["engine.w"], label=lab)
            axes[1].plot(res.t, -contact_torque(res, f"mesh{g}.backlash"), label=f"mesh {g}, {lab}")
            axes[1].plot(res.t, -contact_torque(res, f"sync{k}"), "--", label=f"dog teeth {k}, {lab}")
            axes[2].plot(res.t, -contact_torque(res, names[0] if k == 2 else names[2]), label=f"idle mesh, {lab}")
            axes[3].plot(res.t, -driveline_torque(res), label=lab)
        for ax, lab in zip(axes, ("engine speed [rad/s]", "contact torque, drive +ve [N m]",
                                  "idle path's mesh torque [N m]", "half shafts' torque, drive +ve [N m]")):
            ax.set_ylabel(lab, fontsize=8)
            ax.grid(True)
            ax.legend(fontsize=6)
        axes[-1].set_xlabel("t [s]")
        fig.tight_layout()
        png = out / f"dct_backlash_15dof_{scn}.png"
        fig.savefig(png, dpi=90)
        for ax in axes:
            ax.set_xlim(rec.t_tip, rec.t_tip + 0.2)
        fig.savefig(out / f"dct_backlash_15dof_{scn}_zoom.png", dpi=90)
        plt.close(fig)
        text += [f"![{scn} 15-DOF]({png.name})", "",
                 f"Zoom on the transient: ![{scn} 15-DOF zoom](dct_backlash_15dof_{scn}_zoom.png)", ""]
        _, df = backlash_study(scn, sizes, rec=rec, tr=tr, scheduler=scheduler, plant="15dof")
        cols = [c for c in df.columns if c.startswith("impact")] + ["clunk rate", "energy residual"]
        text += [f"#### {scn}, 15-DOF: impact torque against backlash size (ac.sweep, one compiled model)", "",
                 "| backlash scale | " + " | ".join(cols) + " | losses (engaged mesh) |",
                 "|---:|" + "---:|" * (len(cols) + 1)]
        for _, row in df.iterrows():
            text.append(f"| {row['scale']:g} | " + " | ".join(_fmt(row[c]) for c in cols)
                        + f" | {_fmt(row[f'losses mesh{g}.backlash'], '{:.0f}')} |")
        text.append("")
    text += [f"Wall time of the 15-DOF sections (compilation, from the cache if warm, the runs, the studies, the "
             f"plots): {time.perf_counter() - t_start:.1f} s.", ""]
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="DCT gear-mesh and dog-tooth backlash: tip-in, tip-out, shift")
    ap.add_argument("--scenario", default="all", help=f"one of {', '.join(SCENARIOS)} or 'all' (default)")
    ap.add_argument("--out", default="out")
    ap.add_argument("--workers", default="serial",
                    help="ac.sweep scheduler of the backlash study: 'serial' (default) or a number of processes")
    ap.add_argument("--plant", default="all", help="'4dof', '15dof' (tips only) or 'all' (default)")
    args = ap.parse_args(argv)
    scenarios = SCENARIOS if args.scenario == "all" else (args.scenario,)
    for s in scenarios:
        _check(s, 1.0)
    plants = PLANTS if args.plant == "all" else (args.plant,)
    for p in plants:
        _check_plant(p, "tip_in")
    workers = args.workers if args.workers == "serial" else int(args.workers)
    print(report(args.out, scenarios, scheduler=workers, plants=plants))
    return 0


__all__ = ["model", "simulate", "initial_state", "quasi_static", "backlash_params", "backlash_study", "report",
           "add_backlash_gearbox", "path_contacts", "CosineRamp", "contact_state", "contact_events", "landing",
           "impact_torque", "traverse_time", "clunk", "shuffle", "closed_form_shuffle", "energy_balance", "summary",
           "RUN", "SCENARIOS", "shift_gearbox", "add_backlash_drag", "drag_torques", "drag_elements", "drag_names",
           "PLANTS", "SOLVER_15DOF", "solver_of", "gears_15dof", "state_15dof", "contact_names", "quasi_static_15dof",
           "initial_state_15dof", "model_15dof", "drag_torques_15dof", "energy_balance_15dof", "free_vibration_shuffle",
           "plant_of", "driveline_torque", "MESH_LOADS", "TransmittingElastoBacklash", "TransmittingSpringDamper",
           "tips_shift", "transmitted_loads_15dof", "TransmittingBacklashGear", "mesh_load_comparison",
           "mesh_friction_energy"]

if __name__ == "__main__":
    sys.exit(main())
