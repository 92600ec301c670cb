"""Shift transients in the 15-DOF DCT powertrain (Walker thesis ch. 10, reconstructed): synchroniser pre-selection,
power-on clutch-to-clutch shifts and the two combined, with hydraulic actuation of clutches and synchronisers.

Plant: the 15-DOF powertrain of `acausal.models.dct_powertrain_15dof` (the same `add_plant`, the same component
names), with on each output path a `Synchroniser` (acausal.library.synchroniser) between the shift's gear and the
synchroniser hub instead of the free-vibration model's stiff spring. Its engaged (meshed-teeth) stiffness and
damping are the record's synchroniser spring (`TRANSMISSION.synchronisers.c`, `.d`), so an engaged synchroniser is
the free-vibration model's spring (plus the blocker ring's relative inertia, see below). The engine is the map
`Engine` of acausal.library.powertrain; the road load acts on the vehicle inertia (`RoadLoad`).

    engine map -> engine ==(crankshaft)== dmf_primary ==(dmf_spring)== dmf_secondary - clutch_drum
        clutch_drum =[clutch1]= hub1 ==(input_shaft1)== pinions1 -> mesh1/3/5 -> gear1, gear3, gear5
        clutch_drum =[clutch2]= hub2 ==(input_shaft2)== pinions2 -> mesh2/4/6 -> gear2, gear4, gear6
        gear<a or b> =[sync1: Synchroniser]= sync_hub1 ==(output_shaft1)== pinion1 -> final_drive1 -> carrier
        gear<b or a> =[sync2: Synchroniser]= sync_hub2 ==(output_shaft2)== pinion2 -> final_drive2 -> carrier
        carrier -> differential -> half shafts, wheel hubs, tyres -> vehicle (+ road load)

Scenarios (shift 'a-b', e.g. '3-4' power-on upshift or '4-3' power-on downshift):

* "preselect": gear a drives through its clutch (stuck at line pressure); the other path idles near engine
  speed (held there by the open clutch's drag before the command) with gear b not engaged; at `t_preselect` its
  synchroniser is actuated and engages gear b: its cone torque brakes (upshift) or accelerates (downshift) the
  idle path and reacts on the output shaft (the output-torque disturbance of pre-selection). No clutch shift.
* "shift": both gears engaged from the start; the chapter 9 controller (dct_shift_control.add_controller:
  ShiftLogic, pressure loops, ReducedClutchHydraulics, engine torque cut) hands over clutch a to clutch b.
* "combined": the pre-selection of "preselect", then at the controller's `t_shift` the clutch hand-over of
  "shift" (the synchroniser must reach `engaged` before; the tests check it).

Synchroniser actuation (as acausal.models.synchroniser_engagement): "force" (a ramp to F_max on the sleeve),
"pressure" (a ramp to p_max on the shift-cylinder area), "hydraulic" (the chapter 3 circuit of
acausal.models.synchroniser_actuation: sequencer, on/off solenoids, double-acting shift cylinder). With "force"
and "pressure" the fork mass is added to the sleeve (one body; the energy balance is exact); with "hydraulic" the
cylinder carries its own moving mass. An already engaged synchroniser (`EngagedSynchroniser`, starts in phase
`engaged`) is held on its end stop by a constant fork force `hold_force`.

Drag (`model(drag=True)`, the default; Walker thesis 5.5.1, issue 14): the nonlinear elements of the drag record
`acausal.models.params.drag.PLACEHOLDER_DRAG` added by component name with
`acausal.models.powertrain_drag.add_drag(m, state, linearised=False)` for the pre-shift state (gear a on its
clutch, the other synchroniser holding b, e.g. '3rd_c1_sync2_4th'): bearings of the input and output shafts and
the carrier, the idler gears' needle bearings (against their output shaft), mesh friction, churning, both
clutches' open-disc drag (drum to hub: zero while a clutch is stuck) and the nested input shafts. Mesh loads
(`mesh_loads`): with 'transmitted' (the default) the meshes of the shift's two gears and both final drives are
`GearMeshFrictionTransmitted` elements whose load is the torque their path's synchroniser passes from the gear
to the hub (`TransmittingSynchroniser.tau_transmitted`, reflected to the mesh's pinion; floored smoothly at the
mesh's idle torque): the teeth torque when meshed, the cone torque while synchronising and the chamfer torques
while unblocking and indexing (these through a 0.5 ms lag, which keeps the friction out of the sleeve's
algebraic loop), so the pre-selected gear's mesh carries the cone torque that synchronises the idle path, and
through the hand-over the loss moves from the off-going path's meshes to the on-coming path's. With 'static'
every load is a constant parameter `drag_<mesh>.T_load`, the pre-shift state's (the engaged
gear's mesh and final drive at the record's 50 N m engine torque, the other meshes at their idle torque), the
former behaviour. Why 'transmitted' is the default: before the shift the old gear's mesh transmits the run's
engine torque (about 80 N m at half throttle, not the record's 50 N m), and after the hand-over the static loads
leave the loaded friction on the now idle path and the idle friction on the loaded one; the linearisation does
not need the static model (`linearisation_params` sets the transmitted-load meshes to the state's constant
loads: the same A matrix, tested). The report compares the two options (`mesh_load_comparison`). The oil
temperature is a run-time parameter of every element (`simulate(..., T_oil=...)`, `drag_params`). The drag
replaces the constant 1 N m idle-path placeholder `Shift15Settings.idle_drag`, which is kept as the option
`drag="constant"` (the constant drag the closed form D7 of the synchronising time assumes); `drag=False`: none.
The energy balance counts every element's `loss_power`. The 4-DOF comparison runs `dct_shift_control.simulate`
with its default drag (the same record's nonlinear elements, every mesh at its idle load).

Modelling notes: the Synchroniser takes its blocker ring's inertia relative to the hub (library assumption);
engaged, the ring turns with the gear and the term J_ring (a_gear - a_hub) adds a relative inertia between gear
and synchroniser hub that the free-vibration model does not have: it lowers the highest (gear-on-sync) modes
(measured in the tests and the report). Not modelled: engine harmonics (option `harmonics`; mesh and dog-tooth
backlash: the options `backlash` and `dog_backlash` below; the tips with backlash: chapter 11, `dct_backlash`);
the blocker ring's inertia torque in the mesh loads (`TransmittingSynchroniser`).

PLACEHOLDER DATA: the transmission record, the synchroniser geometry (acausal.models.params.synchroniser), the
controller settings (ShiftSettings) and this model's record (acausal.models.params.shift_15dof): FOUND public
values of other projects and INFERRED magnitudes, NOT the thesis' tables.
Mesh backlash (chapter 11, `model(backlash=scale)`): the meshes of the shift's two gears become `BacklashGear`
contacts (the backlash record `acausal.models.params.backlash`: mesh stiffness, damping, the nominal backlash times
`scale`; add_plant's backlash option with "dog": None, the synchronisers stay), started in contact on the flank of
their quasi-static torque (`mesh_torques`: with backlash the on-coming path's drag is walked through its path, as
its flank depends on it); the contact changes are state events of the contacts (`contact_summary`).
Dog-tooth backlash (chapter 11, `model(dog_backlash=scale)`, independent of `backlash`): both synchronisers'
meshed teeth get the record's dog-tooth backlash `rec.b_dog` times `scale` as their b_teeth, the Synchroniser's
elasto-backlash teeth law (the MSL ElastoBacklash law: zero torque in the gap, pushes only, contacts at state
events); an engaged synchroniser starts in contact on the flank of its quasi-static teeth torque (`dog_flanks`,
`EngagedSynchroniser.phi_teeth0`), a pre-selecting one meshes at the gap centre and takes up the backlash when
it is loaded; b_teeth is a run-time parameter (`backlash_params(..., dog=...)`), 0 the spring-damper teeth
(the model without dog backlash). Contact changes: `dog_contact_state`, `dog_contact_events`, `contact_summary`.
The mesh loads ('transmitted') are unchanged by the backlash: they are loaded by the synchroniser teeth torque,
which the contacts pass on.
Run a scenario and its report: `python -m acausal.models.dct_shift_15dof --scenario combined --shift 3-4 --out out`
(`--backlash 1` adds the run with the nominal mesh backlash against the one without, `--dog-backlash 1` the
nominal dog-tooth backlash in that run).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

import acausal as ac
from acausal import Abs, Component, Eq, Output, Parameter, RotationalFlange, Variable, cos, der, sin
from acausal.errors import ModelError, ParameterError
from acausal.lang.modes import Mode
from acausal.library.blocks import Gain, Ramp
from acausal.library.drag import PartialDragLaw
from acausal.library.powertrain import engine_from_record
from acausal.library.rotational import Clutch, ConstantTorque, Inertia, SpringDamper
from acausal.library.rotational.gears import BacklashGear
from acausal.library.synchroniser import PHASES, Synchroniser
from acausal.library.translational import Force
from acausal.models import dct_shift_control as dsc
from acausal.models.dct_powertrain_15dof import add_plant
from acausal.models.params.backlash import BACKLASH, BacklashRecord
from acausal.models.params.shift_15dof import SHIFT15, Shift15Settings
from acausal.models.params.synchroniser import ENGAGEMENT, GEOMETRY, EngagementParams, SynchroniserGeometry
from acausal.models.params.transmission import TRANSMISSION, Transmission

SCENARIOS = ("preselect", "shift", "combined")
SYNC_ACTUATIONS = ("force", "pressure", "hydraulic")
SHIFTS = dsc.SHIFTS
DRAG_OPTIONS = (True, False, "constant")
"""`model(drag=...)`: True (the drag record's nonlinear elements, default), False (none), 'constant' (the constant
placeholder torque `Shift15Settings.idle_drag` on the idle input shaft)."""
MESH_LOADS = ("static", "transmitted")
"""`model(mesh_loads=...)` with drag=True: 'transmitted' (the default: the shift's gear meshes and both final
drives loaded by the torque their path's synchroniser teeth transmit, `transmitted_meshes`) or 'static' (the
pre-shift state's constant loads, the former behaviour)."""


class TransmittingSynchroniser(Synchroniser):
    """A `Synchroniser` with the torque it passes from the gear to the hub as an output signal, in every phase.
    The torque law of each phase (`Synchroniser.mode_equations`; dct_physics.md 4.3, phases 2, 3, 5, 6, the cone
    and chamfer torques of 4.2), drive positive (gear to hub, -hub.tau up to the blocker ring's inertia torque
    J_ring a_ring, which it leaves out):

        synchronising, clash              tau_slip = sigma * tau_cone        (the slipping cone)
        unblocking                        tau_slip = sigma * tau_index       (the ring chamfer)
        indexing                          tau_slip = dog_side * tau_index    (the dog chamfer)
        meshing, engaged, disengaging     tau_teeth                          (the meshed dog teeth; tau_slip = 0)
        free flies, neutral, tooth_clash  0

        tau_transmitted = tau_teeth + tau_load,   t_load * der(tau_load) = tau_slip - tau_load

    The teeth torque is a function of the states (teeth deflection and slip) and passes unchanged. The cone and
    chamfer torques are not: the sleeve's axial load F_ax is solved with its acceleration, which the unblocking
    kinematics ties to the gear's (the same equations for every phase, fixed incidence), so a mesh friction
    loaded by them directly closes a nonlinear algebraic loop through the path's accelerations. Measured on the
    hydraulic 3-4 pre-selection: two Newton blocks (one per synchroniser), 240 s compile instead of about
    40 s, and the Newton iteration fails at t = 0.011 s. The first-order lag tau_load (time constant t_load,
    0.5 ms against the 11-26 ms cone phases measured; a state) breaks the loop: the mesh friction sees the cone and
    chamfer torque delayed by t_load (docs/shift_15dof.md, mesh loads)."""

    tau_transmitted = Output(unit="N*m", doc="Torque the synchroniser passes from the gear to the hub, "
                                             "tau_teeth + tau_load (drive positive)")
    tau_slip = Variable(unit="N*m", doc="Cone or chamfer torque the phase passes to the hub (0 when meshed)")
    tau_load = Variable(unit="N*m", doc="tau_slip through the first-order lag t_load", start=0.0)
    t_load = Parameter(unit="s", default=5.0e-4, min=0.0, min_exclusive=True,
                       doc="Time constant of the lag of the cone/chamfer torque in tau_transmitted (INFERRED "
                           "0.5 ms: a numerical loop breaker, well below the 11-26 ms cone phases)")

    def equations(self):
        return [*super().equations(), Eq(self.t_load * der(self.tau_load), self.tau_slip - self.tau_load),
                Eq(self.tau_transmitted, self.tau_teeth + self.tau_load)]

    def mode_equations(self, mode):
        if mode in ("synchronising", "clash"):
            law = self.sigma * self.tau_cone
        elif mode == "unblocking":
            law = self.sigma * self.tau_index
        elif mode == "indexing":
            law = self._side() * self.tau_index
        else:
            law = 0
        return [*super().mode_equations(mode), Eq(self.tau_slip, law)]


class EngagedSynchroniser(TransmittingSynchroniser):
    """A `Synchroniser` that starts in phase `engaged` (sleeve on its end stop, dog teeth in mesh): the gear
    already engaged before the scenario. Start it with sleeve travel s = s_end, v = 0 and the teeth deflection
    phi_rel = transmitted torque / c_teeth (phi_lock starts at 0).

    With dog-tooth backlash (b_teeth > 0) the teeth start in contact on the flank f (+1 drive: the gear leads,
    tau_teeth > 0; -1 coast) of that torque: the gap centre sits at phi_teeth0 = -f b_teeth / 2 from phi_lock,
    so that the teeth angle D = phi_rel - phi_lock - phi_teeth0 is f b_teeth / 2 + phi_rel and the same start
    phi_rel = torque / c_teeth is the deflection beyond the gap whatever b_teeth (as the backlash meshes'
    phi_rel0, `mesh_contacts`)."""

    phase = Mode(*PHASES, start="engaged", doc="Engagement phase of the synchroniser (starts engaged)")
    phi_teeth0 = Parameter(unit="rad", default=0.0,
                           doc="Centre of the dog teeth's backlash gap from phi_lock: -flank * b_teeth / 2 for a "
                               "start in contact on that flank (0: at the gap centre)")

    def teeth_angle(self):
        return self.phi_rel - self.phi_lock - self.phi_teeth0


class RoadLoad(Component):
    """Road load on the vehicle inertia (wheel coordinate), forward travel (v >= 0):

        F_road = m g (C_r cos(grade) + sin(grade)) + rho_air C_d A v |v| / 2,  v = r w,  flange.tau = r F_road

    (dct_physics.md section 6.2, D9; the same law as acausal.library.powertrain.Vehicle). `loss_power` is the
    power the road load absorbs, r F_road w (rolling resistance and drag dissipate it; on a grade part of it is
    potential energy, `potential_power`)."""

    flange = RotationalFlange(doc="Vehicle flange (wheel axis)")
    mass = Parameter(unit="kg", doc="Vehicle mass", min=0.0, min_exclusive=True)
    tyre_radius = Parameter(unit="m", doc="Rolling radius", min=0.0, min_exclusive=True)
    C_r = Parameter(unit="1", doc="Rolling resistance coefficient", min=0.0)
    C_d = Parameter(unit="1", doc="Aerodynamic drag coefficient", min=0.0)
    A_front = Parameter(unit="m**2", doc="Frontal area", min=0.0)
    rho_air = Parameter(unit="kg/m**3", doc="Air density", min=0.0)
    g = Parameter(unit="m/s**2", doc="Gravitational acceleration", min=0.0)
    grade = Parameter(unit="rad", doc="Road slope (uphill > 0)", min=-1.5, max=1.5)
    w = Variable(unit="rad/s", doc="Wheel-axis speed of the vehicle")
    v = Variable(unit="m/s", doc="Vehicle speed")
    F_road = Variable(unit="N", doc="Road load force")
    loss_power = Variable(unit="W", doc="Power absorbed by rolling resistance and aerodynamic drag")
    potential_power = Variable(unit="W", doc="Power into potential energy on a grade")

    def equations(self):
        m, g = self.mass, self.g
        roll = m * g * self.C_r * cos(self.grade)
        aero = self.rho_air * self.C_d * self.A_front * self.v * Abs(self.v) / 2
        climb = m * g * sin(self.grade)
        return [*super().equations(), Eq(self.w, der(self.flange.phi)), Eq(self.v, self.tyre_radius * self.w),
                Eq(self.F_road, roll + aero + climb), Eq(self.flange.tau, self.tyre_radius * self.F_road),
                Eq(self.loss_power, (roll + aero) * self.v), Eq(self.potential_power, climb * self.v)]


def _check_mesh_loads(mesh_loads, drag):
    """The effective mesh-load option: None -> 'transmitted' with drag=True, None without drag elements."""
    if mesh_loads is None:
        return "transmitted" if drag is True else None
    if mesh_loads not in MESH_LOADS:
        raise ModelError(f"dct_shift_15dof: mesh_loads = {mesh_loads!r} is not one of {', '.join(MESH_LOADS)}",
                         hint="'static' (the pre-shift state's constant mesh loads) or 'transmitted' (the loads "
                              "follow the torque each path transmits through the hand-over)")
    if drag is not True:
        raise ModelError(f"dct_shift_15dof: mesh_loads = {mesh_loads!r} needs drag=True (drag = {drag!r})",
                         hint="the mesh loads belong to the drag record's mesh-friction elements; leave "
                              "mesh_loads out with drag=False or 'constant'")
    return mesh_loads


def transmitted_meshes(shift: str = "3-4", tr: Transmission = TRANSMISSION) -> dict:
    """The meshes whose load follows the transmitted torque with mesh_loads='transmitted': mesh name ->
    (synchroniser k, k_in). The gear meshes of the shift's two gears a and b (k_in = 1/ratio: the teeth torque
    at the gear reflected to the input-shaft pinion the friction acts on) and both final drives (k_in = 1: the
    teeth torque reaches the final-drive pinion through the synchroniser hub and the output shaft). The idler
    meshes of the other gears keep their idle torque. Neglected in the load: the gear's, synchroniser hub's and
    output pinion's inertia torques and the drag on them (the needle bearing, the output bearings), under 1 N m
    (the tests compare the final-drive load with the output-shaft torque)."""
    a, b = dsc._shift_pair(shift)
    gb = tr.gearbox
    out = {}
    for g in (a, b):
        out[f"mesh{g}"] = (dsc._clutch_of(g), 1.0 / gb.ratio(g))
    for k in (1, 2):
        out[f"final_drive{k}"] = (k, 1.0)
    return out


def _check_drag(drag, T_oil):
    if not any(drag is o for o in (True, False)) and drag != "constant":
        raise ModelError(f"dct_shift_15dof: drag = {drag!r} is not True, False or 'constant'",
                         hint="True: the drag record's nonlinear elements (default); 'constant': the 1 N m "
                              "idle-path placeholder (Shift15Settings.idle_drag); False: no drag")
    if T_oil is not None and not (isinstance(T_oil, (int, float)) and 233.15 <= T_oil <= 433.15):
        raise ParameterError(f"dct_shift_15dof: T_oil = {T_oil!r} K is outside 233.15..433.15 K",
                             hint="the oil temperature of the drag elements in kelvin, e.g. 353.15 (80 degC)")
    if drag is not True and T_oil is not None:
        raise ModelError(f"dct_shift_15dof: T_oil = {T_oil!r} needs drag=True (drag = {drag!r})",
                         hint="the oil temperature is a parameter of the drag record's elements")


def pre_shift_state(shift: str = "3-4") -> str:
    """The 15-DOF shift state before the shift a-b: gear a on its clutch, the other synchroniser holding b
    ('3rd_c1_sync2_4th' for '3-4'); the drag's body speeds and mesh loads are taken in it."""
    from acausal.models.dct_powertrain_15dof import ShiftState
    a, b = dsc._shift_pair(shift)
    k = dsc._clutch_of(a)
    return ShiftState(a, k, a if k == 1 else b, b if k == 1 else a).label


def drag_names(shift: str = "3-4") -> list:
    """Names of the drag elements of `model(shift=..., drag=True)`: 'drag_<element>', one per element of the
    drag record."""
    from acausal.models.params.drag import PLACEHOLDER_DRAG
    return [f"drag_{n}" for n in PLACEHOLDER_DRAG.specs()]


def drag_params(shift: str = "3-4", T_oil: float | None = None) -> dict:
    """Run-time parameters setting the oil temperature T_oil [K] of every drag element ({} for None)."""
    if T_oil is None:
        return {}
    return {f"{n}.T_oil": float(T_oil) for n in drag_names(shift)}


def _check(scenario, shift, sync_actuation, throttle):
    if scenario not in SCENARIOS:
        raise ModelError(f"dct_shift_15dof: scenario {scenario!r} is not one of {', '.join(SCENARIOS)}",
                         hint="'preselect' (synchroniser only), 'shift' (clutch hand-over, next gear engaged), "
                              "'combined' (pre-selection, then the hand-over)")
    if sync_actuation not in SYNC_ACTUATIONS:
        raise ModelError(f"dct_shift_15dof: sync_actuation {sync_actuation!r} is not one of "
                         f"{', '.join(SYNC_ACTUATIONS)}",
                         hint="'hydraulic' is the chapter 3 shift-cylinder circuit; 'force'/'pressure' prescribe "
                              "the fork force or the cylinder pressure")
    if not (isinstance(throttle, (int, float)) and 0.0 <= throttle <= 1.0):
        raise ParameterError(f"dct_shift_15dof: throttle = {throttle!r} is outside 0..1",
                             hint="the driver's throttle position, 0 closed .. 1 full load")
    try:
        return dsc._shift_pair(shift)
    except ModelError as exc:
        raise ModelError(f"dct_shift_15dof: shift {shift!r} is not a shift between neighbouring gears",
                         hint=f"one of {', '.join(SHIFTS)}") from exc


def sync_geometry(tr: Transmission = TRANSMISSION, geometry: SynchroniserGeometry = GEOMETRY) -> SynchroniserGeometry:
    """The synchroniser geometry with the record's engaged stiffness and damping as the meshed teeth's."""
    return dataclasses.replace(geometry, c_teeth=tr.synchronisers.c, d_teeth=tr.synchronisers.d)


def model(*, scenario: str = "combined", shift: str = "3-4", sync_actuation: str = "hydraulic",
          controller: str = "torque", settings: dsc.ShiftSettings = dsc.ShiftSettings(),
          s15: Shift15Settings = SHIFT15, throttle: float = 0.5, harmonics: bool = False,
          tr: Transmission = TRANSMISSION, geometry: SynchroniserGeometry = GEOMETRY,
          engagement: EngagementParams = ENGAGEMENT, drag: bool | str = True, T_oil: float | None = None,
          mesh_loads: str | None = None, backlash: float | None = None, dog_backlash: float | None = None,
          rec: BacklashRecord = BACKLASH, name: str | None = None) -> ac.Model:
    """The 15-DOF powertrain through a scenario (see the module docstring).

    Parameters
    ----------
    scenario : str
        'preselect', 'shift' or 'combined'.
    shift : str
        'from-to' between neighbouring gears, e.g. '3-4' (power-on upshift) or '4-3' (power-on downshift).
    sync_actuation : str
        'force', 'pressure' or 'hydraulic': actuation of the pre-selecting synchroniser.
    controller : str
        'torque' or 'open_loop' (dct_shift_control); unused by 'preselect'.
    settings : ShiftSettings
        Controller settings (dct_shift_control, INFERRED).
    s15 : Shift15Settings
        This model's timing and loads (acausal.models.params.shift_15dof, INFERRED).
    throttle : float
        Driver's throttle 0..1, constant.
    harmonics : bool
        Engine firing harmonics on (needs steps below the firing period: slower).
    tr, geometry, engagement
        Transmission record, synchroniser geometry, chapter 4 actuation record (PLACEHOLDERS).
    drag : bool or str
        True (default): the drag record's nonlinear elements (see the module docstring); 'constant': the
        constant placeholder `s15.idle_drag` on the idle input shaft; False: no drag.
    T_oil : float, optional
        Oil temperature [K]: the default of the elements' run-time parameter T_oil (default: the record's,
        80 degC; drag=True only).
    mesh_loads : str, optional
        'transmitted' (the default with drag=True): the meshes of `transmitted_meshes` are
        `GearMeshFrictionTransmitted` elements loaded by their path's synchroniser teeth torque
        (`TransmittingSynchroniser.tau_transmitted`), so the mesh loss follows the hand-over; 'static': every
        mesh-friction load is the pre-shift state's constant (`state_operating_point`, the record's engine
        torque: the former behaviour). drag=True only.
    backlash : float, optional
        Mesh backlash (chapter 11): the scale of the backlash record's nominal mesh backlash (`rec.b_mesh`;
        0 = the mesh contact springs without gap). The meshes of the shift's two gears (the off-going gear a and
        the on-coming gear b, on their paths) become `BacklashGear` elements (`add_plant(backlash=...)`, "dog":
        None: the synchronisers stay) with the record's mesh stiffness and damping at the gear's angle and
        phi_rel0 = flank b / 2 on the flank of the quasi-static start (`mesh_flanks`); each gear gets its own DOF.
        None (default): the rigid meshes, the model without backlash unchanged.
    dog_backlash : float, optional
        Dog-tooth backlash (chapter 11): the scale of the record's nominal dog-tooth backlash (`rec.b_dog`)
        on both synchronisers' meshed teeth, `b_teeth = dog_backlash * rec.b_dog` (the Synchroniser's
        elasto-backlash teeth law, MSL ElastoBacklash; the teeth stiffness and damping stay the record's
        engaged synchroniser, `sync_geometry`). An engaged synchroniser starts in contact on the flank of its
        quasi-static teeth torque (`dog_flanks`, `EngagedSynchroniser.phi_teeth0`); a pre-selecting one meshes
        at the gap centre. b_teeth is a run-time parameter: the model has the same structure whatever the
        scale (None, the default, and 0 give b_teeth = 0, the spring-damper teeth); `backlash_params(...,
        dog=...)` changes it on a compiled model. Independent of `backlash` (the meshes).
    rec : BacklashRecord
        Backlash record (PLACEHOLDER, acausal.models.params.backlash) of the mesh stiffness, damping, backlash
        and the dog-tooth backlash.
    """
    a, b = _check(scenario, shift, sync_actuation, throttle)
    _check_drag(drag, T_oil)
    mesh_loads = _check_mesh_loads(mesh_loads, drag)
    _check_backlash(backlash)
    _check_backlash(dog_backlash, "dog_backlash")
    if controller not in ("torque", "open_loop"):
        raise ModelError(f"dct_shift_15dof: controller {controller!r} is not 'torque' or 'open_loop'",
                         hint="the chapter 9 controllers of dct_shift_control")
    k_off, k_on = dsc._clutch_of(a), dsc._clutch_of(b)
    m = ac.Model(name or f"dct_shift_15dof_{scenario}_{a}{b}")
    eng = tr.engine if harmonics else dataclasses.replace(tr.engine, harmonic_orders=(), harmonic_amplitudes=(),
                                                          harmonic_phases=())
    inputs = {"throttle": throttle} if scenario != "preselect" else {"throttle": throttle, "tau_reduction": 0.0}
    source = m.add(engine_from_record("engine_source", eng, **inputs))
    geo = sync_geometry(tr, geometry)
    target = {k_off: a, k_on: b}
    preselect = scenario in ("preselect", "combined")
    syncs = {}
    teeth = {}
    if dog_backlash is not None:
        teeth = dog_teeth(dog_backlash, scenario, shift, rec, tr, throttle=throttle, s15=s15, geometry=geometry,
                          drag=drag, T_oil=T_oil, mesh_loads=mesh_loads)

    def couple(m, k, gears, sync_hub):
        kw = {**geo.kwargs(), **teeth.get(k, {})}
        if k == k_on and preselect:
            if sync_actuation != "hydraulic":
                kw["m_sleeve"] = geo.m_sleeve + engagement.m_fork
            kw.pop("phi_teeth0", None)
            sync = m.add(TransmittingSynchroniser(f"sync{k}", **kw))
        else:
            sync = m.add(EngagedSynchroniser(f"sync{k}", **kw))
            hold = m.add(Force(f"hold{k}", f=s15.hold_force))
            m.connect(hold.flange, sync.sleeve)
        m.connect(sync_hub.flange_a, sync.hub)
        m.connect(gears[target[k]].flange_b, sync.gear)
        syncs[k] = sync

    forces = {k_off: 1.0, k_on: 0.0} if scenario == "preselect" else None
    contacts = None
    if backlash is not None:
        flanks = mesh_flanks(scenario, shift, tr, throttle=throttle, s15=s15, geometry=geometry, drag=drag,
                             T_oil=T_oil, mesh_loads=mesh_loads)
        contacts = mesh_contacts(backlash, shift, flanks, rec, tr)
    parts = add_plant(m, tr, source.flange, couple=couple, clutch_forces=forces, backlash=contacts)
    road = m.add(RoadLoad("road_load", mass=tr.vehicle.mass, tyre_radius=tr.vehicle.tyre_radius,
                          C_r=tr.vehicle.C_r, C_d=tr.vehicle.C_d, A_front=tr.vehicle.A_front,
                          rho_air=tr.vehicle.rho_air, g=tr.vehicle.g, grade=tr.vehicle.grade))
    m.connect(parts["vehicle"].flange_b, road.flange)
    if drag == "constant":
        idle = m.add(ConstantTorque("idle_drag", tau_constant=-s15.idle_drag))
        m.connect(parts[f"pinions{k_on}"].flange_b, idle.flange)
    elif drag is True:
        from acausal.models.powertrain_drag import add_drag
        signals = None
        if mesh_loads == "transmitted":
            signals = {n: (syncs[k].tau_transmitted, k_in) for n, (k, k_in) in transmitted_meshes(shift, tr).items()}
        add_drag(m, pre_shift_state(shift), T_oil=T_oil, linearised=False, tr=tr, load_signals=signals)
    if preselect:
        _add_sync_actuation(m, syncs[k_on], sync_actuation, s15, engagement, geo)
    if scenario != "preselect":
        dsc.add_controller(m, tr, shift, controller=controller, settings=settings, source=source,
                           hubs={k: parts[f"hub{k}"] for k in (1, 2)},
                           clutches={k: parts[f"clutch{k}"] for k in (1, 2)}, J_engine=tr.J_engine_side)
    return m


def _add_sync_actuation(m, sync, actuation, s15, e: EngagementParams, geo: SynchroniserGeometry):
    """Push the pre-selecting synchroniser's sleeve from s15.t_preselect (the actuations of
    acausal.models.synchroniser_engagement, started at the pre-selection command)."""
    t0 = s15.t_preselect
    if actuation == "hydraulic":
        from acausal.models.synchroniser_actuation import circuit
        late = 1.0e3                      # never within a run
        schedule = {"sequencer": (max(t0 - 0.02, 0.0), late), "fill_a": (t0, late), "vent_b": (t0, late),
                    "fill_b": (late, late + 1.0), "vent_a": (late, late + 1.0)}
        cyl = circuit(m, schedule=schedule, s_max=geo.s_end + 1e-3)
        m.connect(cyl.flange, sync.sleeve)
        return
    fork = m.add(Force("fork"))
    if actuation == "force":
        cmd = m.add(Ramp("force_cmd", height=e.F_max, duration=e.t_rise, start_time=t0))
        m.connect(cmd.y, fork.f)
    else:
        cmd = m.add(Ramp("pressure_cmd", height=e.p_max, duration=e.t_rise, start_time=t0))
        area = m.add(Gain("piston_area", k=e.A_piston))
        m.connect(cmd.y, area.u)
        m.connect(area.y, fork.f)
    m.connect(fork.flange, sync.sleeve)


# -- the quasi-static start ---------------------------------------------------------------------------------------
def operating_point(shift: str = "3-4", tr: Transmission = TRANSMISSION, *, throttle: float = 0.5) -> dict:
    """Engine speed, vehicle speed and engine torque before the shift (dct_shift_control.operating_point: an
    upshift starts at 3000 rpm, a downshift at 2000 rpm, in the old gear)."""
    return dsc.operating_point(shift, tr, throttle=throttle)


def initial_state(scenario: str = "combined", shift: str = "3-4", tr: Transmission = TRANSMISSION, *,
                  throttle: float = 0.5, s15: Shift15Settings = SHIFT15, geometry: SynchroniserGeometry = GEOMETRY,
                  engagement: EngagementParams = ENGAGEMENT, drag: bool | str = True,
                  T_oil: float | None = None, mesh_loads: str | None = None, backlash: float | None = None,
                  dog_backlash: float | None = None, rec: BacklashRecord = BACKLASH) -> dict:
    """x0 for simulate(): the powertrain accelerating quasi-statically in the old gear a (clutch a stuck):
    every body at its speed, every spring and engaged synchroniser deflected by the torque it carries at the
    common acceleration (walked from the engine to the road); the on-coming path engaged in gear b ("shift")
    or idling at engine speed, decelerated by its drag only, with its synchroniser in neutral ("preselect",
    "combined"); the controller's actuators at rest at their commands (dct_shift_control).

    The drag (`drag_torques`, the elements' laws at these speeds): the part on the idle path decelerates it;
    the rest loads the accelerating powertrain, taken as a torque at the carrier (its place inside the gearbox
    changes only the gearbox's own spring deflections, by the drag torque over their stiffness). With
    mesh_loads='transmitted' the meshes of `transmitted_meshes` are loaded at the start by the synchroniser
    teeth torque of the start itself (found by fixed-point iteration: the drag changes that torque by a few
    tenths of a N m, the iteration converges to 1e-9 N m in a few steps).

    With `backlash` (a model with mesh backlash, `model(backlash=...)`): the two backlash meshes start in
    contact on the flank of their quasi-static torque (`mesh_torques`), deflected by it, phi_rel = -T / c
    (with phi_rel0 = flank b / 2 the same deflection whatever b), without relative speed.

    With `dog_backlash` (`model(dog_backlash=...)`): the engaged synchronisers' teeth start deflected by their
    torque beyond the gap on its flank (phi_rel = T / c_teeth as without backlash: `EngagedSynchroniser.
    phi_teeth0` puts the gap beside it). With either backlash the on-coming path's drag is walked through its
    path (`_initial_state`'s route: the flanks depend on it)."""
    _check_backlash(backlash)
    _check_backlash(dog_backlash, "dog_backlash")
    x0, _, T_mesh = _start(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, mesh_loads,
                           route=backlash is not None or dog_backlash is not None)
    if backlash is not None:
        for g, T in T_mesh.items():
            x0[f"mesh{g}.backlash.phi_rel"] = -T / rec.c_mesh(g, tr)
            x0[f"mesh{g}.backlash.w_rel"] = 0.0
    return x0


def _start(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, mesh_loads, route=False):
    """(x0 without backlash states, teeth torque per synchroniser, torque per backlash mesh) of the
    quasi-static start, with the fixed-point iteration of the transmitted mesh loads."""
    mesh_loads = _check_mesh_loads(mesh_loads, drag)
    if mesh_loads != "transmitted":
        return _initial_state(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, None, route)
    from acausal.models.params.drag import PLACEHOLDER_DRAG as rec
    idle = {s.name: s.T_idle for s in rec.meshes}
    meshes = transmitted_meshes(shift, tr)
    loads, T_sync = None, None
    for _ in range(20):
        out = _initial_state(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, loads, route)
        T_new = out[1]
        if T_sync is not None and max(abs(T_new[k] - T_sync[k]) for k in (1, 2)) < 1e-9:
            break
        T_sync = T_new
        loads = {n: math.hypot(k_in * T_sync[k], idle[n]) for n, (k, k_in) in meshes.items()}
    return out


def mesh_torques(scenario: str = "shift", shift: str = "3-4", tr: Transmission = TRANSMISSION, *,
                 throttle: float = 0.5, s15: Shift15Settings = SHIFT15, geometry: SynchroniserGeometry = GEOMETRY,
                 drag: bool | str = True, T_oil: float | None = None, mesh_loads: str | None = None) -> dict:
    """Gear g -> torque [N m] the mesh of the shift's gear g passes from its pinion to the gear at the
    quasi-static start of `initial_state` (at the gear's angle, drive positive): gear a the torque of the
    driving path; gear b engaged ("shift") what the output shaft must supply to accelerate the on-coming input
    side against its drag (the open clutch's drag pushes it forward: negative when that drag is the larger), or
    free ("preselect", "combined") what gear b needs to follow the decelerating idle path against its own
    drag (needle bearing, churning)."""
    return _start(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, mesh_loads, route=True)[2]


def mesh_flanks(scenario: str = "shift", shift: str = "3-4", tr: Transmission = TRANSMISSION, **kw) -> dict:
    """Gear g -> +1 (drive flank) or -1 (coast flank) of the backlash meshes at the start (`mesh_torques`)."""
    return {g: 1 if T >= 0 else -1 for g, T in mesh_torques(scenario, shift, tr, **kw).items()}


def teeth_torques(scenario: str = "shift", shift: str = "3-4", tr: Transmission = TRANSMISSION, *,
                  throttle: float = 0.5, s15: Shift15Settings = SHIFT15, geometry: SynchroniserGeometry = GEOMETRY,
                  drag: bool | str = True, T_oil: float | None = None, mesh_loads: str | None = None) -> dict:
    """Synchroniser k -> its dog teeth's torque tau_teeth [N m] (gear to hub, drive positive) at the quasi-static
    start of `initial_state` with backlash (the on-coming path's drag walked through its path): the driving
    path's the engine torque at the gear less the inertia torques; an engaged on-coming path's ("shift") the
    torque that accelerates its input side against its drag, positive when its open clutch's drag pushes it
    forward harder than its inertia needs; a free one ("preselect", "combined"): 0 (not in mesh)."""
    return _start(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, mesh_loads, route=True)[1]


def dog_flanks(scenario: str = "shift", shift: str = "3-4", tr: Transmission = TRANSMISSION, **kw) -> dict:
    """Synchroniser k -> +1 (drive flank: the gear leads) or -1 (coast flank) of its engaged dog teeth at the
    start (`teeth_torques`); only the synchronisers that start engaged."""
    a, b = dsc._shift_pair(shift)
    engaged = {dsc._clutch_of(a)} | ({dsc._clutch_of(b)} if scenario == "shift" else set())
    return {k: 1 if T >= 0 else -1 for k, T in teeth_torques(scenario, shift, tr, **kw).items() if k in engaged}


def dog_teeth(scale: float, scenario: str = "shift", shift: str = "3-4", rec: BacklashRecord = BACKLASH,
              tr: Transmission = TRANSMISSION, **kw) -> dict:
    """Synchroniser k -> its teeth parameters in `model(dog_backlash=scale)`: b_teeth = scale * rec.b_dog and,
    for an engaged one, phi_teeth0 = -flank * b_teeth / 2 (`dog_flanks`; `kw`: the start's options)."""
    _check_backlash(scale, "dog_backlash")
    b = scale * rec.b_dog
    flanks = dog_flanks(scenario, shift, tr, **kw)
    return {k: {"b_teeth": b, **({"phi_teeth0": -flanks[k] * b / 2} if k in flanks else {})} for k in (1, 2)}


def mesh_contacts(backlash: float, shift: str, flanks: dict, rec: BacklashRecord = BACKLASH,
                  tr: Transmission = TRANSMISSION) -> dict:
    """The `add_plant(backlash=...)` option of `model(backlash=...)`: on each path the shift's gear, "dog": None
    (the synchroniser of `couple`), the mesh with the record's stiffness `rec.c_mesh(g)`, damping `rec.d_mesh`
    and backlash `backlash * rec.b_mesh(g)` at the gear's angle, phi_rel0 = flank b / 2."""
    a, b = dsc._shift_pair(shift)
    out = {}
    for g in (a, b):
        bm = backlash * rec.b_mesh(g, tr)
        out[dsc._clutch_of(g)] = {"gear": g, "dog": None, "mesh": {"c": rec.c_mesh(g, tr), "d": rec.d_mesh,
                                                                   "b": bm, "phi_rel0": flanks[g] * bm / 2}}
    return out


def backlash_params(scale: float | None, scenario: str = "shift", shift: str = "3-4",
                    rec: BacklashRecord = BACKLASH, tr: Transmission = TRANSMISSION, *, dog: float | None = None,
                    **kw) -> dict:
    """Runtime parameters that set the mesh backlash of a compiled `model(backlash=...)` to `scale` x the
    record's (b and phi_rel0 of both backlash meshes; None: leave the meshes) and, with `dog`, the dog-tooth
    backlash of both synchronisers to `dog` x the record's (`dog_teeth`: b_teeth, and phi_teeth0 of the engaged
    ones; any model of the scenario, the structure does not depend on it). The initial state stays valid: it
    does not depend on either backlash (with the same start route: a model with some backlash)."""
    out = {}
    if scale is not None:
        _check_backlash(scale)
        flanks = mesh_flanks(scenario, shift, tr, **kw)
        for c in mesh_contacts(scale, shift, flanks, rec, tr).values():
            out.update({f"mesh{c['gear']}.{n}": c["mesh"][n] for n in ("b", "phi_rel0")})
    if dog is not None:
        for k, p in dog_teeth(dog, scenario, shift, rec, tr, **kw).items():
            out.update({f"sync{k}.{n}": v for n, v in p.items()})
    return out


def backlash_meshes(shift: str = "3-4") -> tuple:
    """The contact elements of `model(backlash=...)`: (off-going gear a's, on-coming gear b's), 'mesh<g>.backlash'."""
    a, b = dsc._shift_pair(shift)
    return (f"mesh{a}.backlash", f"mesh{b}.backlash")


def _check_backlash(backlash, option: str = "backlash"):
    if backlash is None:
        return
    if isinstance(backlash, bool) or not isinstance(backlash, (int, float)) or not (0.0 <= backlash <= 10.0) \
            or not math.isfinite(backlash):
        what = ("the scale of the backlash record's nominal mesh backlash (1 = nominal, 0 = the mesh contact "
                "springs without gap); None: the rigid meshes (no backlash)") if option == "backlash" else \
               ("the scale of the backlash record's nominal dog-tooth backlash b_dog (1 = nominal, 0 = the "
                "spring-damper teeth); None: no dog-tooth backlash")
        raise ParameterError(f"dct_shift_15dof: {option} = {backlash!r} is not a scale in 0..10", hint=what)


def _initial_state(scenario, shift, tr, throttle, s15, geometry, drag, T_oil, loads, route=False):
    """(x0, teeth torque of each synchroniser [N m], torque of the shift's two meshes [N m]) of `initial_state`;
    `loads`: mesh name -> T_load of the meshes whose load is not the pre-shift state's (None: all static).
    `route` (the start of the backlash model): the drag on the on-coming path's input side (its open clutch,
    bearings, idler meshes and gears) is walked through that path, so that its input shaft, mesh and
    synchroniser carry it (with backlash the flank of the on-coming mesh depends on it), instead of being
    lumped at the carrier with the rest of the drag (the same total power, the same acceleration); False: the
    start of the model without backlash, unchanged."""
    a, b = dsc._shift_pair(shift)
    gb, c, v, e, f, sy = tr.gearbox, tr.clutches, tr.vehicle, tr.engine, tr.dmf, tr.synchronisers
    k_off, k_on = dsc._clutch_of(a), dsc._clutch_of(b)
    fd, ra, rb = gb.final_drive, gb.ratio(a), gb.ratio(b)
    op = operating_point(shift, tr, throttle=throttle)
    w_w = op["v"] / v.tyre_radius
    i_a = ra * fd
    w_e, w_o = w_w * i_a, w_w * fd
    gears = {1: (1, 3, 5), 2: (2, 4, 6)}
    J_in = {1: gb.J_input_odd, 2: gb.J_input_even}
    engaged_idle = scenario == "shift"
    T_e, T_r = op["T_engine"], v.road_torque(op["v"])
    T_d, T_drag_wheel = 0.0, 0.0                       # idle-path drag at the pinions; the rest at the wheels
    if drag == "constant":
        T_d = s15.idle_drag
    elif drag is True:
        T_d, T_drag_wheel = drag_torques(scenario, shift, w_e, tr, T_oil=T_oil, loads=loads)
    i_b = rb * fd
    Q = dict.fromkeys(("hub1", "hub2", "input_odd", "input_even", *(f"gear{g}" for g in range(1, 7))), 0.0)
    if drag is True:
        Q.update(body_drag(scenario, shift, w_e, tr, T_oil=T_oil, loads=loads))
    elif drag == "constant":
        Q["input_odd" if k_on == 1 else "input_even"] = -s15.idle_drag
    Q_hub = Q[f"hub{k_on}"] if route and drag is True else 0.0
    if route and drag is True and engaged_idle:
        # the on-coming input side's drag walked through its path (not lumped at the carrier): the same power
        Q_path = Q[f"hub{k_on}"] + Q["input_odd" if k_on == 1 else "input_even"]
        Q_path += sum(Q[f"gear{g}"] / gb.ratio(g) for g in gears[k_on] if g != b)
        T_d, T_drag_wheel = -Q_path, T_drag_wheel + Q_path * i_b
    # reflected inertia (wheel coordinate) of everything moving with the wheels
    J_up = e.J + f.J_primary + f.J_secondary + c.J_drum + c.J_hub + J_in[k_off]
    J_eq = J_up * i_a ** 2 + sum(gb.J_gear * (i_a / gb.ratio(g)) ** 2 for g in gears[k_off])
    J_eq += 2 * (sy.J_hub + gb.J_output) * fd ** 2 + gb.J_differential + 2 * gb.J_side_gear
    J_eq += 2 * (v.J_wheel_hub + v.J_tyre) + v.J
    J_idle_p = c.J_hub + J_in[k_on] + sum(gb.J_gear / gb.ratio(g) ** 2 for g in gears[k_on])  # at the pinions
    load = T_r + T_drag_wheel
    if engaged_idle:
        J_eq += J_idle_p * i_b ** 2
        load += T_d * i_b
    alpha = (T_e * i_a - load) / J_eq                 # wheel acceleration [rad/s^2]
    a_e, a_o = alpha * i_a, alpha * fd
    x0 = {}
    T = T_e - e.J * a_e
    x0["crankshaft.phi_rel"] = -T / e.c_crankshaft
    T -= f.J_primary * a_e
    x0["dmf_spring.phi_rel"] = -T / f.c
    T -= (f.J_secondary + c.J_drum + c.J_hub) * a_e
    x0[f"input_shaft{k_off}.phi_rel"] = -T / gb.c_input_shaft
    T -= J_in[k_off] * a_e + sum(gb.J_gear * a_e / gb.ratio(g) ** 2 for g in gears[k_off] if g != a)
    T_sync = {k_off: T * ra - gb.J_gear * a_e / ra}
    if engaged_idle:
        a_p = alpha * i_b
        x0[f"input_shaft{k_on}.phi_rel"] = (c.J_hub * a_p - Q_hub) / gb.c_input_shaft
        need = (J_idle_p - sum(gb.J_gear / gb.ratio(g) ** 2 for g in gears[k_on] if g == b)) * a_p + T_d
        T_sync[k_on] = -(need * rb + gb.J_gear * a_o)
        w_idle = w_o * rb
    else:
        a_idle = -T_d / J_idle_p
        if route:                                     # the hub's own drag and inertia: -T_down / c
            x0[f"input_shaft{k_on}.phi_rel"] = (c.J_hub * a_idle - Q_hub) / gb.c_input_shaft
        else:                                         # the start without backlash, as before
            x0[f"input_shaft{k_on}.phi_rel"] = -c.J_hub * a_idle / gb.c_input_shaft
        T_sync[k_on] = 0.0
        w_idle = w_e
    T_carrier = 0.0
    for k in (1, 2):
        T_os = T_sync[k] - sy.J_hub * a_o
        x0[f"output_shaft{k}.phi_rel"] = -T_os / gb.c_output_shaft
        T_carrier += fd * (T_os - gb.J_output * a_o)
    T_carrier -= T_drag_wheel
    T_side = (T_carrier - gb.J_differential * alpha) / 2
    for side in ("l", "r"):
        T = T_side - gb.J_side_gear * alpha
        x0[f"half_shaft_{side}.phi_rel"] = -T / gb.c_half_shaft
        T -= v.J_wheel_hub * alpha
        x0[f"tyre_sidewall_{side}.phi_rel"] = -T / v.c_tyre_sidewall
        T -= v.J_tyre * alpha
        x0[f"tyre_slip_{side}.phi_rel"] = -T / v.c_tyre
    for name in ("crankshaft", "dmf_spring", "input_shaft1", "input_shaft2", "output_shaft1", "output_shaft2",
                 "half_shaft_l", "half_shaft_r", "tyre_sidewall_l", "tyre_sidewall_r", "tyre_slip_l", "tyre_slip_r"):
        x0[f"{name}.w_rel"] = 0.0
    x0.update({"engine.w": w_e, "dmf_primary.w": w_e, "dmf_secondary.w": w_e, f"pinions{k_off}.w": w_e,
               f"pinions{k_on}.w": w_idle, "vehicle.w": w_w})
    for k in (1, 2):
        x0[f"sync_hub{k}.w"] = w_o
    geo = sync_geometry(tr, geometry)
    for k in (1, 2):
        if k == k_on and not engaged_idle:
            x0.update({f"sync{k}.s": 0.0, f"sync{k}.v": 0.0, f"sync{k}.phi_rel": 0.0})
        else:
            x0.update({f"sync{k}.s": geo.s_end, f"sync{k}.v": 0.0, f"sync{k}.phi_rel": T_sync[k] / geo.c_teeth,
                       f"sync{k}.w_rel": 0.0})
    if scenario != "preselect":
        x0.update(dsc.controller_initial_state(shift, tr))
    # the torques of the shift's two meshes (at the gear angle, pinion to gear), for the backlash meshes' start
    T_mesh = {a: T_sync[k_off] + gb.J_gear * a_o}
    if engaged_idle:
        shaft = "input_odd" if k_on == 1 else "input_even"
        at_pinions = Q[f"hub{k_on}"] - c.J_hub * a_p + Q[shaft] - J_in[k_on] * a_p
        at_pinions += sum((Q[f"gear{g}"] - gb.J_gear * a_p / gb.ratio(g)) / gb.ratio(g) for g in gears[k_on] if g != b)
        T_mesh[b] = at_pinions * rb
    else:
        T_mesh[b] = gb.J_gear * a_idle / rb - Q[f"gear{b}"]
    return x0, T_sync, T_mesh


def _x0_speeds(scenario: str, shift: str, w_e: float, tr: Transmission = TRANSMISSION) -> dict:
    """Speeds [rad/s] of the drag record's bodies at the start (`initial_state`): engine speed w_e in gear a;
    the idle path at engine speed with gear b free ("preselect", "combined") or engaged in gear b ("shift")."""
    a, b = dsc._shift_pair(shift)
    gb = tr.gearbox
    k_off, k_on = dsc._clutch_of(a), dsc._clutch_of(b)
    w_o = w_e / gb.ratio(a)
    w_in = {k_off: w_e, k_on: w_o * gb.ratio(b) if scenario == "shift" else w_e}
    held = {a} | ({b} if scenario == "shift" else set())
    sp = {"drum": w_e, "hub1": w_in[1], "hub2": w_in[2], "input_odd": w_in[1], "input_even": w_in[2],
          "output1": w_o, "output2": w_o, "carrier": w_o / gb.final_drive, "housing": 0.0}
    for g in range(1, len(gb.gear_ratios) + 1):
        sp[f"gear{g}"] = w_o if g in held else w_in[1 if g % 2 else 2] / gb.ratio(g)
    return sp


def body_drag(scenario: str, shift: str, w_e: float, tr: Transmission = TRANSMISSION, *,
              T_oil: float | None = None, loads: dict | None = None) -> dict:
    """Drag torque [N m] on each body of the drag record (its body names: 'hub2', 'input_even', 'gear4', ...;
    driving positive) at the start speeds of `_x0_speeds` (engine speed w_e): each element's law at its
    relative speed, -tau on its body, +tau on its reference; mesh loads as `drag_torques`."""
    from acausal.models.params.drag import PLACEHOLDER_DRAG as rec
    from acausal.models.params.drag import state_operating_point
    sp = _x0_speeds(scenario, shift, w_e, tr)
    _, static = state_operating_point(pre_shift_state(shift), p=tr)
    loads = {**static, **{n: {"T_load": float(v)} for n, v in (loads or {}).items()}}
    T = rec.T_oil if T_oil is None else float(T_oil)
    Q = dict.fromkeys(sp, 0.0)
    for name, e in rec.elements().items():
        body, against = rec.location(name)
        tau = float(e.torque(sp[body] - sp[against], T_oil=T, **loads.get(name, {})))
        Q[body] -= tau
        Q[against] += tau
    return Q


def drag_torques(scenario: str, shift: str, w_e: float, tr: Transmission = TRANSMISSION, *,
                 T_oil: float | None = None, loads: dict | None = None) -> tuple[float, float]:
    """(T_idle, T_wheel) [N m] of the drag elements of `model(drag=True)` at the start speeds (`_x0_speeds`,
    engine speed w_e): the decelerating torque on the idle path reflected to its pinions (power-equivalent,
    0 for "shift": no idle path) and the rest of the drag power as a torque at the wheel speed. Each element's
    torque from its own law (acausal.library.drag, `torque(w_rel)`) with the pre-shift state's mesh loads, or
    for the meshes in `loads` (mesh name -> T_load [N m]) those loads."""
    from acausal.models.params.drag import PLACEHOLDER_DRAG as rec
    from acausal.models.params.drag import state_operating_point
    a, b = dsc._shift_pair(shift)
    k_on = dsc._clutch_of(b)
    sp = _x0_speeds(scenario, shift, w_e, tr)
    _, static = state_operating_point(pre_shift_state(shift), p=tr)
    loads = {**static, **{n: {"T_load": float(v)} for n, v in (loads or {}).items()}}
    T = rec.T_oil if T_oil is None else float(T_oil)
    idle = set() if scenario == "shift" else {f"hub{k_on}", "input_odd" if k_on == 1 else "input_even",
                                              *(f"gear{g}" for g in range(1, 7) if g % 2 == k_on % 2)}
    w_idle = sp[f"hub{k_on}"]
    P, T_on_idle = 0.0, 0.0
    for name, e in rec.elements().items():
        body, against = rec.location(name)
        tau = float(e.torque(sp[body] - sp[against], T_oil=T, **loads.get(name, {})))
        P += tau * (sp[body] - sp[against])                # taken from the bodies (>= 0)
        if body in idle:
            T_on_idle -= tau * sp[body] / w_idle
        if against in idle:
            T_on_idle += tau * sp[against] / w_idle
    w_wheel = sp["carrier"]
    return -T_on_idle, (P + T_on_idle * w_idle) / w_wheel


def t_end_of(scenario: str = "combined", settings: dsc.ShiftSettings = dsc.ShiftSettings(),
             s15: Shift15Settings = SHIFT15) -> float:
    """Stop time of a scenario [s]."""
    if scenario == "preselect":
        return s15.t_preselect_end
    s = settings
    return s.t_shift + s.torque_phase + s.inertia_phase + s.post + s15.after_shift


def run_options() -> dict:
    """Solver options of every scenario: BDF (the meshed synchroniser teeth, 2 kHz, and the hydraulic circuit
    are stiff)."""
    return dict(method="BDF", rtol=1e-6, max_step=1e-3)


def simulate(scenario: str = "combined", shift: str = "3-4", *, sync_actuation: str = "hydraulic",
             controller: str = "torque", settings: dsc.ShiftSettings = dsc.ShiftSettings(),
             s15: Shift15Settings = SHIFT15, throttle: float = 0.5, tr: Transmission = TRANSMISSION,
             t_end: float | None = None, drag: bool | str = True, T_oil: float | None = None,
             mesh_loads: str | None = None, backlash: float | None = None, dog_backlash: float | None = None,
             rec: BacklashRecord = BACKLASH, **kw):
    """Compile and simulate one scenario from its quasi-static start; returns the result (its `stats` carry
    `wall_time` and `real_time_factor` = simulated time / wall time of the integration). `drag`, `mesh_loads`:
    see `model`; `T_oil` [K]: the oil temperature of the drag elements, a run-time parameter (default: the
    record's); `backlash`, `dog_backlash`, `rec`: the mesh and dog-tooth backlash of `model` (None: none)."""
    _check_drag(drag, T_oil)
    mesh_loads = _check_mesh_loads(mesh_loads, drag)
    m = model(scenario=scenario, shift=shift, sync_actuation=sync_actuation, controller=controller,
              settings=settings, s15=s15, throttle=throttle, tr=tr, drag=drag, mesh_loads=mesh_loads,
              backlash=backlash, dog_backlash=dog_backlash, rec=rec)
    cm = ac.compile_model(m)
    opts = run_options()
    opts.update(kw)
    if drag is True and T_oil is not None:
        opts["params"] = {**drag_params(shift, T_oil), **opts.get("params", {})}
    t_end = t_end_of(scenario, settings, s15) if t_end is None else t_end
    x0 = initial_state(scenario, shift, tr, throttle=throttle, s15=s15, drag=drag, T_oil=T_oil,
                       mesh_loads=mesh_loads, backlash=backlash, dog_backlash=dog_backlash, rec=rec)
    res = ac.simulate(cm, t_end, x0=x0, **opts)
    res.stats["real_time_factor"] = t_end / res.stats["wall_time"]
    res.model = m
    res.scenario = dict(scenario=scenario, shift=shift, sync_actuation=sync_actuation, controller=controller,
                        settings=settings, s15=s15, throttle=throttle, drag=drag, T_oil=T_oil,
                        mesh_loads=mesh_loads, backlash=backlash, dog_backlash=dog_backlash)
    return res


RUN = dict(t_end=t_end_of(), **run_options(), x0=initial_state(),
           plot=[["engine.w", "clutch_drum.w", "hub1.w", "hub2.w"], ["clutch1.tau", "clutch2.tau"],
                 ["sync2.s"], ["sync2.tau_cone", "sync2.tau_teeth", "sync1.tau_teeth"],
                 ["half_shaft_l.tau", "half_shaft_r.tau"], ["vehicle.a"]])
"""The default scenario (combined pre-selection and 3-4 power-on upshift, hydraulic synchroniser actuation) for
`acausal run acausal.models.dct_shift_15dof`."""


# -- energy balance, signals, metrics -----------------------------------------------------------------------------
def _integral(t, y):
    t, y = np.asarray(t, float), np.asarray(y, float)
    return float(np.sum(np.diff(t) * 0.5 * (y[1:] + y[:-1])))


def energy_balance(res, m: ac.Model | None = None) -> dict:
    """Energy balance of a run [J], every term from the model's components (`m`, default `res.model`):

    work = engine work (integral of `engine_source.power`) + actuator work on the synchroniser sleeves
    (integral of F_a v of every Synchroniser); stored = change of the kinetic energy of every Inertia, the
    spring energy of every SpringDamper, each Synchroniser's sleeve and ring kinetic energy, teeth spring and
    detent potential, and the contact energy c/2 (|D| - b/2)^2 beyond the gap of every backlash mesh
    (`BacklashGear`, with the run's b, c, phi_rel0); dissipated = integral of the loss power of every
    SpringDamper, Clutch, Synchroniser, backlash mesh (its damping and the elastic energy the no-pulling law
    releases) and the RoadLoad, the loss power of every drag element (acausal.library.drag, `loss_power`), the
    work of the constant idle drag (drag='constant'), and each Synchroniser's impact energy E_impact
    (plastic impacts); potential = road-load work into height (grade). residual = work - stored - dissipated
    - potential. Returns the terms and per-component dissipation."""
    m = res.model if m is None else m
    t = res.t
    stored = np.zeros_like(t, dtype=float)
    loss, work_act, diss_parts = np.zeros_like(stored), np.zeros_like(stored), {}
    impact = 0.0
    potential = 0.0
    for name, comp in m.components.items():
        val = comp.value
        if isinstance(comp, Inertia):
            stored = stored + 0.5 * val("J") * res[f"{name}.w"] ** 2
        elif isinstance(comp, SpringDamper):
            stored = stored + 0.5 * val("c") * (res[f"{name}.phi_rel"] - val("phi_rel0")) ** 2
            loss = loss + res[f"{name}.loss_power"]
            diss_parts[name] = _integral(t, res[f"{name}.loss_power"])
        elif isinstance(comp, Clutch):
            loss = loss + res[f"{name}.loss_power"]
            diss_parts[name] = _integral(t, res[f"{name}.loss_power"])
        elif isinstance(comp, Synchroniser):
            x = res[f"{name}.s"] / val("s_detent")
            e_det = val("F_detent") * val("s_detent") * math.exp(0.5) * (1 - np.exp(-x ** 2 / 2))
            stored = stored + (0.5 * val("m_sleeve") * res[f"{name}.v"] ** 2
                               + 0.5 * val("J_ring") * res[f"{name}.w_ring"] ** 2
                               + 0.5 * val("c_teeth") * res[f"{name}.teeth_deflection"] ** 2 + e_det)
            loss = loss + res[f"{name}.loss_power"]
            e_imp = float(res[f"{name}.E_impact"][-1] - res[f"{name}.E_impact"][0])
            impact += e_imp
            diss_parts[name] = _integral(t, res[f"{name}.loss_power"]) + e_imp
            work_act = work_act + res[f"{name}.F_a"] * res[f"{name}.v"]
        elif isinstance(comp, RoadLoad):
            loss = loss + res[f"{name}.loss_power"]
            diss_parts[name] = _integral(t, res[f"{name}.loss_power"])
            potential = _integral(t, res[f"{name}.potential_power"])
        elif isinstance(comp, PartialDragLaw):
            loss = loss + res[f"{name}.loss_power"]
            diss_parts[name] = _integral(t, res[f"{name}.loss_power"])
        elif isinstance(comp, BacklashGear):
            b, c, off = (res.params[f"{name}.{p}"] for p in ("b", "c", "phi_rel0"))
            D = res[f"{name}.backlash.phi_rel"] - off
            stored = stored + 0.5 * c * np.maximum(np.abs(D) - b / 2, 0.0) ** 2
            loss = loss + res[f"{name}.backlash.loss_power"]
            diss_parts[name] = _integral(t, res[f"{name}.backlash.loss_power"])
        elif isinstance(comp, ConstantTorque):
            p = -res[f"{name}.tau"] * res[f"{name}.w"]
            loss = loss + p
            diss_parts[name] = _integral(t, p)
    engine = _integral(t, res["engine_source.power"])
    actuator = _integral(t, work_act)
    d_stored = float(stored[-1] - stored[0])
    dissipated = _integral(t, loss) + impact
    work = engine + actuator
    return dict(engine_work=engine, actuator_work=actuator, work=work, stored=d_stored, dissipated=dissipated,
                potential=potential, residual=work - d_stored - dissipated - potential, parts=diss_parts,
                drag=drag_energy(res, m))


def drag_energy(res, m: ac.Model | None = None) -> float:
    """Energy [J] the drag took over the run: the loss integrals of the drag elements (or the work of the
    constant idle drag, drag='constant'); 0 without drag."""
    m = res.model if m is None else m
    total = 0.0
    for name, comp in m.components.items():
        if isinstance(comp, PartialDragLaw):
            total += _integral(res.t, res[f"{name}.loss_power"])
        elif isinstance(comp, ConstantTorque) and name == "idle_drag":
            total += _integral(res.t, -res[f"{name}.tau"] * res[f"{name}.w"])
    return total


class Signals:
    """A result with the derived signals of the comparison: `output_torque` (drive torque of both half shafts,
    positive driving, N m) and `vehicle_a` (vehicle acceleration, m/s^2); any other name reads the result.
    `t_from` drops the samples before it (the pre-selection of the combined scenario, whose on-coming clutch
    starts without slip, is not part of the shift)."""

    def __init__(self, res, tr: Transmission = TRANSMISSION, t_from: float | None = None):
        self.res, self._r = res, tr.vehicle.tyre_radius
        t = np.asarray(res.t)
        self._keep = slice(None) if t_from is None else t >= t_from
        self.t = t[self._keep]

    def __getitem__(self, name):
        if name == "output_torque":
            y = -(np.asarray(self.res["half_shaft_l.tau"]) + np.asarray(self.res["half_shaft_r.tau"]))
        elif name == "vehicle_a":
            y = np.asarray(self.res["vehicle.a"]) * self._r
        else:
            y = np.asarray(self.res[name])
        return y[self._keep]


def metrics(res, shift: str = "3-4", *, settings: dsc.ShiftSettings = dsc.ShiftSettings(),
            tr: Transmission = TRANSMISSION):
    """Shift-quality metrics (acausal.analysis.shift_quality) of a 'shift' or 'combined' run, with the same
    definitions and windows as dct_shift_control.metrics, from the start of the 0.2 s pre-shift window on."""
    from acausal.analysis.shift_quality import shift_quality
    a, b = dsc._shift_pair(shift)
    return shift_quality(Signals(res, tr, t_from=settings.t_shift - 0.2), t_start=settings.t_shift,
                         offgoing=f"clutch{dsc._clutch_of(a)}",
                         oncoming=f"clutch{dsc._clutch_of(b)}", output_torque="output_torque",
                         acceleration="vehicle_a", sign=1.0, upshift=b > a, window=0.2)


def sync_events(res, k: int) -> dict:
    """Phase -> first time synchroniser k entered it (from res.events)."""
    out = {}
    for ev in res.events:
        if ev.component == f"sync{k}" and ev.to_mode not in out:
            out[ev.to_mode] = ev.t
    return out


def preselection_summary(res, shift: str = "3-4", s15: Shift15Settings = SHIFT15, tr: Transmission = TRANSMISSION):
    """Effect of the pre-selection on the driveline: output torque before the command (mean over 25 ms), its
    largest deviation while the synchroniser works (command to engaged + 50 ms), the synchronising time, the cone
    energy and the energy the drag took over the run [J] (`drag_energy`)."""
    a, b = dsc._shift_pair(shift)
    k = dsc._clutch_of(b)
    sig = Signals(res, tr)
    t, T = res.t, sig["output_torque"]
    ev = sync_events(res, k)
    t0 = s15.t_preselect
    pre = (t < t0) & (t >= t0 - 0.025)
    T0 = float(np.mean(T[pre]))
    t_eng = ev.get("engaged", math.nan)
    win = (t >= t0) & (t <= (t_eng if not math.isnan(t_eng) else t[-1]) + 0.05)
    dev = T[win] - T0
    i = int(np.argmax(np.abs(dev)))
    t_s, t_u = ev.get("synchronising", math.nan), ev.get("unblocking", math.nan)
    sync_loss = res[f"sync{k}.loss_power"]
    return dict(T_before=T0, max_deviation=float(dev[i]), max_deviation_rel=float(dev[i]) / T0,
                t_synchronising=t_s, t_unblocking=t_u, t_engaged=t_eng, sync_time=t_u - t_s,
                cone_energy=_integral(t, sync_loss),
                drag_energy=drag_energy(res), phases=ev)


# -- one model, two analyses ---------------------------------------------------------------------------------------
def linearisation_params(state: str, *, drag: bool | str = True, mesh_loads: str | None = None) -> dict:
    """Parameters that make the transient model's drag, linearised, the drag of the free-vibration model
    `dct_powertrain_15dof.model(state)`: every mesh at the constant load of `state` (`state_operating_point`,
    the record's engine torque) and the elements `state` locks (`locked_elements`: the needle bearings of the
    held gears, which the free-vibration model leaves out) switched off (f0 = f1 = 0). The stuck clutch's drag
    spans a rigid joint and changes nothing. A constant-load mesh ('static', and the idler meshes) gets
    `T_load`; a mesh loaded by its synchroniser ('transmitted': the meshes of the state's two held gears and
    both final drives) gets k_in = 0 and T_idle = that load, which makes it the constant-load element exactly
    (T_load = sqrt(0 + T_idle**2)), so one compiled model serves the run and the free-vibration comparison.
    {} without drag elements (drag not True)."""
    if drag is not True:
        return {}
    from acausal.models.dct_powertrain_15dof import parse_state
    from acausal.models.params.drag import PLACEHOLDER_DRAG as rec
    from acausal.models.params.drag import BearingSpec, locked_elements, state_operating_point
    mesh_loads = _check_mesh_loads(mesh_loads, drag)
    _, loads = state_operating_point(state)
    st = parse_state(state)
    followed = set()
    if mesh_loads == "transmitted":
        followed = {f"mesh{g}" for g in (st.sync1, st.sync2) if g is not None} | {"final_drive1", "final_drive2"}
    out = {}
    for s in rec.meshes:
        load = loads.get(s.name, {}).get("T_load", s.T_idle)
        if s.name in followed:
            out.update({f"drag_{s.name}.k_in": 0.0, f"drag_{s.name}.T_idle": load})
        else:
            out[f"drag_{s.name}.T_load"] = load
    for name in sorted(locked_elements(state)):
        if isinstance(rec.specs()[name], BearingSpec):
            out.update({f"drag_{name}.f0": 0.0, f"drag_{name}.f1": 0.0})
    return out


def free_vibration_reference(res, t_point: float, state: str, tr: Transmission = TRANSMISSION) -> ac.Model:
    """The free-vibration model of `state` with the transient run's drag at its operating point: for a run with
    the drag elements (drag=True), `dct_powertrain_15dof.model(state, engine_speed=the run's engine speed at
    t_point, T_oil=the run's)` (tangent damping, the model's default); otherwise drag=False (the constant
    placeholder torque has no damping)."""
    from acausal.models import dct_powertrain_15dof as d15
    sc = getattr(res, "scenario", None) or {}
    if sc.get("drag", True) is not True:
        return d15.model(state=state, tr=tr, drag=False)
    w_e = float(np.interp(t_point, res.t, res["engine.w"]))
    return d15.model(state=state, tr=tr, engine_speed=w_e, T_oil=sc.get("T_oil"))


def frequency_comparison(res, t_point: float, state: str, tr: Transmission = TRANSMISSION) -> list:
    """Natural frequencies [Hz] of the free-vibration model of `state` (`free_vibration_reference`: the same
    drag linearised at the same operating point, or both without) against the transient model linearised at
    `res.at(t_point)` (a steady point of that clutch state, with `linearisation_params`), with the blocker
    rings' inertia as modelled and with it switched off (J_ring = 1e-8): rows (free vibration, transient,
    transient without ring inertia), each the transient eigenvalue nearest the free-vibration one."""
    from acausal.models import dct_powertrain_15dof as d15
    cm = ac.compile_model(res.model)
    op = res.at(t_point)
    sc = getattr(res, "scenario", None) or {}
    pl = linearisation_params(state, drag=sc.get("drag", True), mesh_loads=sc.get("mesh_loads"))

    def osc(lin):
        ev = np.linalg.eigvals(lin.A)
        return ev[ev.imag > 1e-6]
    ref = osc(ac.linearize(ac.compile_model(free_vibration_reference(res, t_point, state, tr)),
                           modes=d15.modes_of(state)))
    ring = osc(ac.linearize(cm, op, params=pl))
    no_ring = osc(ac.linearize(cm, op, params={**pl, "sync1.J_ring": 1e-8, "sync2.J_ring": 1e-8}))
    rows = []
    for e in sorted(ref, key=abs):
        f_ring = abs(ring[np.argmin(np.abs(np.abs(ring) - abs(e)))])
        f_no = abs(no_ring[np.argmin(np.abs(no_ring - e))])
        rows.append((abs(e) / (2 * math.pi), f_ring / (2 * math.pi), f_no / (2 * math.pi)))
    return rows


# -- comparison with the 4-DOF model, reports, command line --------------------------------------------------------
def _after(res, sig, t0):
    t = np.asarray(res.t)
    y = np.asarray(sig)
    return y[t >= t0]


def comparison(res15, res4, shift: str = "3-4", settings: dsc.ShiftSettings = dsc.ShiftSettings()) -> dict:
    """The numbers of the 4-DOF / 15-DOF comparison of one shift: label -> (15-DOF value, 4-DOF value, unit).

    Output torque = drive torque of the half shafts (15-DOF: both half shafts; 4-DOF: its driveline spring,
    half shafts and sidewalls in series), from the shift command on; oscillation after the shift from the
    vehicle acceleration after lock-up (shift_quality's shuffle); the shift-quality metrics of both."""
    q15, q4 = metrics(res15, shift, settings=settings), dsc.metrics(res4, shift, settings=settings)
    T15 = _after(res15, Signals(res15)["output_torque"], settings.t_shift)
    T4 = _after(res4, -np.asarray(res4["driveline.tau"]), settings.t_shift)
    rows = _metric_rows(q15, q4, T15, T4, levels="pair")
    return dict(rows=rows, q15=q15, q4=q4)


def mesh_friction_energy(res, m: ac.Model | None = None) -> float:
    """Energy [J] the mesh friction took over the run: the loss integrals of the drag record's gear meshes and
    final drives (`drag_mesh<g>`, `drag_final_drive<k>`)."""
    from acausal.models.params.drag import PLACEHOLDER_DRAG as rec
    m = res.model if m is None else m
    return sum(_integral(res.t, res[f"drag_{s.name}.loss_power"]) for s in rec.meshes
               if f"drag_{s.name}" in m.components)


def _metric_rows(qa, qb, Ta, Tb, *, levels: str | None) -> dict:
    """label -> (a, b, unit) of the shift-quality metrics qa, qb of two runs and their output torques Ta, Tb
    after the shift command. The mean output torque before and after the shift: two rows (levels="mean"),
    one row of (before, after) pairs ("pair") or none (None)."""
    rows = {"shift time": (qa.shift_time, qb.shift_time, "s"),
            "peak output torque": (float(Ta.max()), float(Tb.max()), "N m"),
            "minimum output torque": (float(Ta.min()), float(Tb.min()), "N m")}
    if levels == "mean":
        rows["output torque before the shift (mean)"] = (qa.output_torque_pre, qb.output_torque_pre, "N m")
        rows["output torque after the shift (mean)"] = (qa.output_torque_post, qb.output_torque_post, "N m")
    elif levels == "pair":
        rows["output torque before / after (mean)"] = ((qa.output_torque_pre, qa.output_torque_post),
                                                       (qb.output_torque_pre, qb.output_torque_post), "N m")
    rows.update({"torque hole": (qa.torque_hole, qb.torque_hole, "N m"),
                 "overshoot": (qa.overshoot, qb.overshoot, "N m"),
                 "oscillation frequency after lock-up": (qa.shuffle_frequency_hz, qb.shuffle_frequency_hz, "Hz"),
                 "oscillation damping ratio (decay)": (qa.shuffle_damping_ratio, qb.shuffle_damping_ratio, "1"),
                 "oscillation amplitude": (qa.shuffle_amplitude, qb.shuffle_amplitude, "m/s^2"),
                 "peak jerk": (qa.peak_jerk, qb.peak_jerk, "m/s^3"),
                 "VDV (unweighted)": (qa.vdv, qb.vdv, "m/s^1.75")})
    for c in qa.clutch_energy:
        rows[f"energy {c}"] = (qa.clutch_energy[c], qb.clutch_energy[c], "J")
    return rows


def _both_rows(res_a, res_b, shift, settings, levels):
    """`_metric_rows` of two 15-DOF runs."""
    return _metric_rows(metrics(res_a, shift, settings=settings), metrics(res_b, shift, settings=settings),
                        _after(res_a, Signals(res_a)["output_torque"], settings.t_shift),
                        _after(res_b, Signals(res_b)["output_torque"], settings.t_shift), levels=levels)


def mesh_load_comparison(res_t, res_s, shift: str = "3-4",
                         settings: dsc.ShiftSettings = dsc.ShiftSettings()) -> dict:
    """The shift metrics and the drag energy of two runs of one scenario, the first with the transmitted mesh
    loads (mesh_loads='transmitted'), the second with the pre-shift state's static loads ('static'):
    label -> (transmitted, static, unit); labels as `comparison`, plus 'drag energy (all elements)' and
    'mesh friction energy' [J]. A 'preselect' run has only the energy rows."""
    rows = {}
    if (getattr(res_t, "scenario", None) or {}).get("scenario") != "preselect":
        rows = _both_rows(res_t, res_s, shift, settings, "mean")
    rows["drag energy (all elements)"] = (drag_energy(res_t), drag_energy(res_s), "J")
    rows["mesh friction energy"] = (mesh_friction_energy(res_t), mesh_friction_energy(res_s), "J")
    return rows


def _difference_rows(rows: dict) -> list:
    """Markdown table rows `| label | unit | a | b | difference |` of rows label -> (a, b, unit): the relative
    difference, or the absolute one where both are below the unit's floor (`_FLOOR`: a clutch that carries
    nothing has no relative difference)."""
    out = []
    for label, (a, b, unit) in rows.items():
        den, floor = max(abs(a), abs(b)), _FLOOR.get(unit, 0.0)
        if not (np.isfinite(den) and den > 0):
            rel = "-"
        elif den < floor:
            rel = f"{a - b:+.3g} {unit} (both below {floor:g} {unit})"
        else:
            rel = f"{100 * (a - b) / den:+.2f} %"
        out.append(f"| {label} | {unit} | {a:.5g} | {b:.5g} | {rel} |")
    return out


def _mesh_load_section(res_t, res_s, shift, settings, eb_s) -> list:
    """Markdown lines: the transmitted-load run against the static-load run (`mesh_load_comparison`)."""
    rows = mesh_load_comparison(res_t, res_s, shift, settings)
    lines = ["## Mesh loads: transmitted vs static", "",
             "The same scenario twice: with the mesh-friction loads following the torque each path's synchroniser "
             "passes to its gear (`mesh_loads='transmitted'`, this report's run: the dog-teeth torque once meshed, "
             "the cone or chamfer torque through a 0.5 ms lag while it synchronises or indexes; the engaged gears' "
             "meshes and both final drives, floored at the idle torque) and with the pre-shift state's constant loads "
             "(`'static'`: the record's 50 N m engine torque on the old gear's mesh and its final drive through "
             "the whole run, every other mesh at its idle torque).", "",
             "| quantity | unit | transmitted | static | difference |", "|---|---|---:|---:|---:|"]
    lines += _difference_rows(rows)
    lines += ["", f"Energy balance of the static-load run: residual {eb_s['residual']:.2g} J of "
              f"{eb_s['engine_work']:.1f} J engine work.", ""]
    return lines


def contact_summary(res, shift: str = "3-4", settings: dsc.ShiftSettings = dsc.ShiftSettings()) -> dict:
    """Backlash contacts of a run of `model(backlash=..., dog_backlash=...)` from the controller's first action
    (t_shift - t_prep) on: element -> dict(losses, regains: counts of the located contact changes
    (`dct_backlash.contact_events`), first_loss [s], landing [s] and flank (+1 drive / -1 coast) of the first
    landing on the other flank (`dct_backlash.landing`), impact [N m]: the peak |contact torque| over 20 ms
    from that landing (`dct_backlash.impact_torque`; None without a flank change), final_flank). Elements: the
    backlash meshes 'mesh<g>.backlash' of a run with mesh backlash and the synchronisers 'sync1', 'sync2' of a
    run with dog-tooth backlash (b_teeth > 0; `dog_contact_events`, their teeth torque)."""
    from acausal.models import dct_backlash as bl
    t0 = settings.t_shift - settings.t_prep
    out = {}
    for k in (1, 2):
        if res.params.get(f"sync{k}.b_teeth", 0.0) > 0:
            ev = dog_contact_events(res, k, t0)
            out[f"sync{k}"] = dict(losses=len(ev["losses"]), regains=len(ev["regains"]),
                                   first_loss=ev["losses"][0] if ev["losses"] else None, landing=ev["landing"],
                                   flank=ev["landing_flank"], impact=ev["impact"],
                                   final_flank=int(dog_contact_state(res, k)[-1]))
    for e in backlash_meshes(shift):
        if f"{e.split('.')[0]}.b" not in res.params:
            continue
        ev = bl.contact_events(res, e, t0)
        t_land = bl.landing(res, e, t0)
        st = bl.contact_state(res, e)
        out[e] = dict(losses=len(ev.losses), regains=len(ev.regains),
                      first_loss=ev.losses[0] if ev.losses else None, landing=t_land,
                      flank=None if t_land is None else int(st[np.searchsorted(res.t, t_land, side="right") - 1]),
                      impact=bl.impact_torque(res, e, t0), final_flank=int(st[-1]))
    return out


def dog_contact_state(res, k: int) -> np.ndarray:
    """Contact of synchroniser k's dog teeth over res.t: +1 on the drive flank (D > b_teeth/2: the gear leads,
    tau_teeth > 0), -1 on the coast flank (D < -b_teeth/2), 0 in the gap or out of mesh (phases other than
    meshing, engaged, disengaging); D = phi_rel - phi_lock - phi_teeth0 (`EngagedSynchroniser`), b_teeth and
    phi_teeth0 from the run's parameters. With b_teeth = 0: the sign of D (+1 at 0) while in mesh.

    A contact change is a state event of the teeth's relations D > b/2, D < -b/2 (not a phase: not in
    res.events); the result holds its instant twice, both samples at |D| = b/2: the first takes the state
    before, the second the state after (as `dct_backlash.contact_state` for the elasto-backlash elements)."""
    b = res.params[f"sync{k}.b_teeth"]
    D = res[f"sync{k}.phi_rel"] - res[f"sync{k}.phi_lock"] - res.params.get(f"sync{k}.phi_teeth0", 0.0)
    meshed = np.isin(np.asarray(res.modes[f"sync{k}"]), ("meshing", "engaged", "disengaging"))
    if b <= 0:
        return np.where(meshed, np.where(D >= 0, 1, -1), 0)
    st = np.where(D > b / 2, 1, np.where(D < -b / 2, -1, 0)) * meshed
    on_edge = np.abs(np.abs(D) - b / 2) <= 1e-9 * b
    n = len(st)
    for i in np.flatnonzero((np.diff(res.t) == 0) & on_edge[:-1] & on_edge[1:] & meshed[:-1] & meshed[1:]):
        if i > 0:
            st[i] = st[i - 1]
        if i + 2 < n:
            st[i + 1] = st[i + 2]
    return st


def dog_contact_events(res, k: int, t_from: float = 0.0, window: float = 0.02) -> dict:
    """Contact changes of synchroniser k's dog teeth after t_from (`dog_contact_state`): dict(losses, regains:
    times [s] of flank -> gap and gap -> flank, regained_flank: the flank of each regain; landing, landing_flank:
    the first instant on a flank other than the state at t_from (the end of a traverse of the gap; the first
    contact if the teeth were in the gap or out of mesh at t_from) and that flank, impact: the peak |tau_teeth|
    [N m] over `window` s from it (None without landing))."""
    st_all = dog_contact_state(res, k)
    keep = res.t >= t_from
    tt, st = res.t[keep], st_all[keep]
    losses, regains, flank = [], [], []
    for i in np.flatnonzero(st[1:] != st[:-1]) + 1:
        if st[i] == 0 and st[i - 1] != 0:
            losses.append(float(tt[i]))
        elif st[i] != 0 and st[i - 1] == 0:
            regains.append(float(tt[i]))
            flank.append(int(st[i]))
    other = np.flatnonzero((st != 0) & (st != st[0]))
    landing = float(tt[other[0]]) if len(other) else None
    impact = None
    if landing is not None:
        near = (res.t >= landing) & (res.t <= landing + window)
        impact = float(np.max(np.abs(res[f"sync{k}.tau_teeth"][near])))
    return dict(losses=losses, regains=regains, regained_flank=flank, landing=landing,
                landing_flank=None if landing is None else int(st[other[0]]), impact=impact)


def backlash_comparison(res_b, res_0, shift: str = "3-4",
                        settings: dsc.ShiftSettings = dsc.ShiftSettings()) -> dict:
    """Shift-quality rows of a run with mesh backlash against the same scenario without: label -> (with,
    without, unit): the rows of `mesh_load_comparison` without the mean output torque levels and the energy
    rows."""
    return _both_rows(res_b, res_0, shift, settings, None)


def _backlash_section(res_b, res_0, shift, settings, scale, dog=None) -> list:
    """Markdown lines: the run with mesh backlash `scale` (None: none) and dog-tooth backlash `dog` (None:
    none) against the report's run without."""
    eb = energy_balance(res_b)
    parts = ([f"mesh {scale:g}"] if scale is not None else []) + ([f"dog teeth {dog:g}"] if dog is not None else [])
    mesh_text = ("the meshes of the shift's two gears as elasto-backlash contacts (`model(backlash=...)`: the "
                 "backlash record's mesh stiffness and damping, backlash scaled; started in contact at the "
                 "quasi-static preload)") if scale is not None else "rigid meshes"
    dog_text = ("both synchronisers' dog teeth with the record's dog-tooth backlash scaled "
                "(`model(dog_backlash=...)`: the Synchroniser's elasto-backlash teeth, MSL ElastoBacklash law; an "
                "engaged synchroniser started in contact on the flank of its quasi-static torque, a pre-selecting "
                "one meshing at the gap centre)") if dog is not None else "dog teeth without backlash"
    lines = [f"## Backlash ({', '.join(parts)} x the record's nominal)", "",
             f"The same scenario with {mesh_text} and {dog_text}.", "",
             "| contact | losses | regains | first loss [s] | landing on the other flank [s] | flank | "
             "impact torque [N m] | flank at the end |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    def f(x, fmt):
        return "-" if x is None else format(x, fmt)
    for e, c in contact_summary(res_b, shift, settings).items():
        lines.append(f"| {e} | {c['losses']} | {c['regains']} | {f(c['first_loss'], '.4f')} | "
                     f"{f(c['landing'], '.4f')} | {f(c['flank'], '+d')} | {f(c['impact'], '.1f')} | "
                     f"{c['final_flank']:+d} |")
    lines += ["", "(mesh<g>.backlash: a gear mesh, sync<k>: a synchroniser's dog teeth; flank +1: drive, -1: coast; "
              "counted from the controller's first action, t_shift - t_prep.)", "",
              "| quantity | unit | with backlash | without | difference |", "|---|---|---:|---:|---:|"]
    lines += _difference_rows(backlash_comparison(res_b, res_0, shift, settings))
    lines += ["", f"Energy balance of the backlash run: residual {eb['residual']:.2g} J of {eb['engine_work']:.1f} J "
              f"engine work; real-time factor {res_b.stats['real_time_factor']:.3g} ({res_b.stats['method']}).", ""]
    return lines


GOOD_ENOUGH = 0.10
"""Relative difference [1] below which the report calls the 4-DOF model good enough for a quantity."""


_FLOOR = {"s": 1e-3, "N m": 5.0, "J": 1.0, "Hz": 0.01, "1": 1e-3, "m/s^2": 1e-3, "m/s^3": 0.01, "m/s^1.75": 1e-3}
"""Absolute size per unit below which a difference is not counted (a clutch that carries nothing, etc.)."""

_KIND = {"shift time": "timing", "peak output torque": "output-torque levels", "minimum output torque":
         "output-torque levels", "torque hole": "output-torque levels", "overshoot": "output-torque levels",
         "oscillation frequency after lock-up": "oscillation after the shift",
         "oscillation damping ratio (decay)": "oscillation after the shift",
         "oscillation amplitude": "oscillation after the shift", "peak jerk": "comfort (jerk, VDV)",
         "VDV (unweighted)": "comfort (jerk, VDV)"}


def _verdict(rows: dict) -> str:
    """A paragraph generated from the comparison numbers: which quantities the 4-DOF model reproduces within
    GOOD_ENOUGH of the 15-DOF model (relative to the larger of the two, with a per-unit floor; the peak and
    minimum output torque relative to at least the pre-shift output torque, as a minimum near zero would make
    any difference look large) and which not, and from that for which kinds of quantity it is good enough."""
    good, bad, kinds = [], [], {}
    for label, (a, b, unit) in rows.items():
        if isinstance(a, tuple):
            continue
        kind = _KIND.get(label, "clutch energy")
        if not (np.isfinite(a) and np.isfinite(b)):
            bad.append(f"{label} (not defined in one of them)")
            kinds.setdefault(kind, []).append(False)
            continue
        floor = _FLOOR.get(unit, 0.0)
        if label in ("peak output torque", "minimum output torque"):
            floor = max(floor, abs(rows["output torque before / after (mean)"][0][0]))   # the torque level
        rel = abs(a - b) / max(abs(a), abs(b), floor, 1e-300)
        text = f"{label} ({a:.4g} vs {b:.4g} {unit}, {100 * rel:.1f} %)"
        (good if rel <= GOOD_ENOUGH else bad).append(text)
        kinds.setdefault(kind, []).append(rel <= GOOD_ENOUGH)
    out = [f"Against the 15-DOF model (first number) the reduced 4-DOF model (second) is within "
           f"{100 * GOOD_ENOUGH:.0f} % for: " + ("; ".join(good) if good else "none of the quantities") + "."]
    if bad:
        out.append("It is not within that bound for: " + "; ".join(bad) + ".")
    ok = [k for k, v in kinds.items() if all(v)]
    no = [k for k, v in kinds.items() if not all(v)]
    out.append("For this shift and parameter set the reduced model is good enough for "
               + (", ".join(ok) if ok else "none of the kinds of quantity")
               + ("; it is not good enough for " + ", ".join(no) if no else "") + ".")
    return " ".join(out)


def _fmt(x):
    if isinstance(x, tuple):
        return " / ".join(f"{v:.4g}" for v in x)
    return f"{x:.4g}"


def report(scenario: str = "combined", shift: str = "3-4", out: str | Path = "out", *,
           sync_actuation: str = "hydraulic", throttle: float = 0.5,
           settings: dsc.ShiftSettings = dsc.ShiftSettings(), s15: Shift15Settings = SHIFT15,
           T_oil: float | None = None, mesh_loads: str | None = None, backlash: float | None = None,
           dog_backlash: float | None = None) -> Path:
    """Simulate a scenario and write `<out>/dct_shift_15dof_<scenario>_<from><to>.md` (+ .png): shift-quality
    metrics, the 4-DOF comparison (scenarios 'shift' and 'combined'), the pre-selection summary ('preselect',
    'combined'), the run with the other mesh-load option against this one (`mesh_load_comparison`), the energy
    balance and the real-time factor. `mesh_loads`: the option of the report's run (default 'transmitted').
    `backlash`, `dog_backlash` (scenarios 'shift', 'combined'): also the run with mesh and/or dog-tooth
    backlash of those scales and its section (`contact_summary`, `backlash_comparison`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    a, b = _check(scenario, shift, sync_actuation, throttle)
    k_off, k_on = dsc._clutch_of(a), dsc._clutch_of(b)
    mesh_loads = _check_mesh_loads(mesh_loads, True)
    other = "static" if mesh_loads == "transmitted" else "transmitted"
    res = simulate(scenario, shift, sync_actuation=sync_actuation, settings=settings, s15=s15, throttle=throttle,
                   T_oil=T_oil, mesh_loads=mesh_loads)
    res_o = simulate(scenario, shift, sync_actuation=sync_actuation, settings=settings, s15=s15,
                     throttle=throttle, T_oil=T_oil, mesh_loads=other)
    eb = energy_balance(res)
    eb_o = energy_balance(res_o)
    res4 = None
    if scenario != "preselect":
        res4 = dsc.simulate(shift, "torque", settings=settings, throttle=throttle, T_oil=T_oil)
        eb4 = dsc.energy_balance(res4, shift)
    stem = f"dct_shift_15dof_{scenario}_{a}{b}"
    kind = "power-on upshift" if b > a else "power-on downshift"
    text = [f"# 15-DOF DCT, scenario '{scenario}', {a}-{b} {kind}", "",
            "PLACEHOLDER DATA (acausal.models.params.transmission, .synchroniser, .shift_15dof; controller "
            "ShiftSettings): FOUND public values of other projects and INFERRED magnitudes, not the thesis' tables.",
            "", f"Throttle {throttle}, synchroniser actuation '{sync_actuation}'"
            f"{' (unused: both gears are engaged from the start)' if scenario == 'shift' else ''}. Generated by `python -m "
            f"acausal.models.dct_shift_15dof --scenario {scenario} --shift {a}-{b} --sync-actuation "
            f"{sync_actuation}`.", ""]
    if scenario in ("preselect", "combined"):
        ps = preselection_summary(res, shift, s15)
        ph = ", ".join(f"{k} {v:.4f} s" for k, v in ps["phases"].items())
        text += ["## Pre-selection (synchroniser %d engages gear %d)" % (k_on, b), "",
                 f"Command at {s15.t_preselect} s; phases entered: {ph}.", "",
                 "| quantity | value | unit |", "|---|---:|---|",
                 f"| output torque before the command | {ps['T_before']:.1f} | N m |",
                 f"| largest output-torque deviation while synchronising (+50 ms) | {ps['max_deviation']:.1f} "
                 f"({100 * ps['max_deviation_rel']:.1f} %) | N m |",
                 f"| synchronising time (cone slipping) | {1e3 * ps['sync_time']:.2f} | ms |",
                 f"| cone energy | {ps['cone_energy']:.2f} | J |",
                 f"| energy the drag took over the run | {ps['drag_energy']:.1f} | J |", ""]
        if scenario == "combined":
            margin = settings.t_shift - ps["t_engaged"]
            text += [f"The synchroniser is engaged {1e3 * margin:.1f} ms before the clutch hand-over starts "
                     f"(t_shift = {settings.t_shift} s; the off-going clutch's preparation starts at "
                     f"{settings.t_shift - settings.t_prep:.2f} s).", ""]
    if res4 is not None:
        cmp = comparison(res, res4, shift, settings)
        text += ["## 4-DOF vs 15-DOF", "",
                 "The 4-DOF run is `dct_shift_control.simulate` (same controller, settings, throttle and start "
                 "speeds; no pre-selection: its next gear is engaged from the start). Drag on both sides: the "
                 "drag record's nonlinear elements (15-DOF: `powertrain_drag.add_drag(linearised=False)`, the "
                 f"meshes at the {'transmitted' if mesh_loads == 'transmitted' else 'pre-shift state' + chr(39) + 's'}"
                 " loads; 4-DOF: dct_shift_control's default, "
                 "`dct_powertrain_4dof.add_drag_elements`, every mesh at its idle load), oil at "
                 f"{_oil_degC(res)} degC.", "",
                 "| quantity | unit | 15-DOF | 4-DOF |", "|---|---|---:|---:|"]
        for label, (x15, x4, unit) in cmp["rows"].items():
            text.append(f"| {label} | {unit} | {_fmt(x15)} | {_fmt(x4)} |")
        caveat = ([] if scenario == "shift" else
                  ["", "In this scenario the 15-DOF run also carries the after-effects of the pre-selection (the "
                   "cone torque pulse excites the shuffle mode before the shift, see the pre-shift output torque "
                   "level) that the 4-DOF run, started with both gears engaged, does not have; the 'shift' "
                   "scenario compares the two models on the hand-over alone."])
        text += ["", _verdict(cmp["rows"]), *caveat, "", "## Shift quality (acausal.analysis.shift_quality; VDV unweighted)",
                 "", _markdown({"15-DOF": cmp["q15"], "4-DOF": cmp["q4"]}), ""]
    if scenario != "preselect":
        from acausal.models.dct_powertrain_15dof import ShiftState
        q = metrics(res, shift, settings=settings)
        before = ShiftState(a, k_off, a if k_off == 1 else b, b if k_off == 1 else a).label
        after = ShiftState(b, k_on, a if k_on == 2 else b, b if k_on == 2 else a).label
        points = ((settings.t_shift - 0.03, before), (min(res.t[-1] - 0.05, q.t_lockup + 0.5), after))
        text += ["## One model, two analyses: linearised transient model vs free-vibration model", "",
                 "Natural frequencies [Hz] of `dct_powertrain_15dof.model(state)` and of this model linearised at "
                 "a steady point of the same clutch state (J_ring -> 0: the blocker rings' relative inertia "
                 "switched off). Both with the same drag, linearised at the same point: the free-vibration model "
                 "with its default tangent drag at the run's engine speed and oil temperature "
                 "(`free_vibration_reference`), the transient model's nonlinear drag linearised there with the "
                 "state's mesh loads and without the needle bearings the state locks (`linearisation_params`).",
                 ""]
        for t_p, state in points:
            rows = frequency_comparison(res, t_p, state)
            text += [f"State {state} (t = {t_p:.2f} s):", "",
                     "| free vibration | transient | difference | transient, J_ring -> 0 | difference |",
                     "|---:|---:|---:|---:|---:|"]
            for f0, f1, f2 in rows:
                text.append(f"| {f0:.4g} | {f1:.4g} | {100 * (f1 - f0) / f0:+.3f} % | {f2:.4g} | "
                            f"{100 * (f2 - f0) / f0:+.1e} % |")
            text.append("")
    res_t, res_s = (res, res_o) if mesh_loads == "transmitted" else (res_o, res)
    text += _mesh_load_section(res_t, res_s, shift, settings, energy_balance(res_s))
    if (backlash is not None or dog_backlash is not None) and scenario != "preselect":
        res_b = simulate(scenario, shift, sync_actuation=sync_actuation, settings=settings, s15=s15,
                         throttle=throttle, T_oil=T_oil, mesh_loads=mesh_loads, backlash=backlash,
                         dog_backlash=dog_backlash)
        text += _backlash_section(res_b, res, shift, settings, backlash, dog_backlash)
    text += ["## Checks", "", "Energy balance: work = stored-energy change + dissipated (+ potential); "
             "dissipated includes the drag (the drag elements' `loss_power`).", "",
             "| run | engine work [J] | actuator work [J] | stored energy change [J] | "
             "dissipated [J] | of which drag [J] | residual [J] |", "|---|---:|---:|---:|---:|---:|---:|",
             f"| 15-DOF ({mesh_loads} mesh loads) | {eb['engine_work']:.1f} | {eb['actuator_work']:.3f} | "
             f"{eb['stored']:.1f} | {eb['dissipated']:.1f} | {eb['drag']:.1f} | {eb['residual']:.2g} |",
             f"| 15-DOF ({other} mesh loads) | {eb_o['engine_work']:.1f} | {eb_o['actuator_work']:.3f} | "
             f"{eb_o['stored']:.1f} | {eb_o['dissipated']:.1f} | {eb_o['drag']:.1f} | {eb_o['residual']:.2g} |"]
    if res4 is not None:
        text.append(f"| 4-DOF | {eb4['work']:.1f} | 0 | {eb4['stored']:.1f} | {eb4['dissipated']:.1f} | "
                    f"{eb4['drag']:.1f} | {eb4['residual']:.2g} |")
    rtf = res.stats["real_time_factor"]
    text += ["", f"Real-time factor of the 15-DOF run (simulated time / wall time of the integration, "
             f"{res.stats['method']}, {res.stats['nsteps']} steps, {res.stats['n_events']} events): {rtf:.3g} "
             f"({res.t[-1]:.2f} s simulated in {res.stats['wall_time']:.1f} s on this machine, under the load of "
             "the moment).", ""]
    sig = Signals(res)
    fig, axes = plt.subplots(5, 1, figsize=(8, 13), sharex=True)
    axes[0].plot(res.t, res["engine.w"], label="engine (15-DOF)")
    axes[0].plot(res.t, res[f"hub{k_off}.w"], label=f"hub {k_off}")
    axes[0].plot(res.t, res[f"hub{k_on}.w"], label=f"hub {k_on}")
    axes[1].plot(res.t, -res["clutch1.tau"], label="clutch 1 (15-DOF)")
    axes[1].plot(res.t, -res["clutch2.tau"], label="clutch 2 (15-DOF)")
    axes[2].plot(res.t, sig["output_torque"], label="15-DOF")
    axes[3].plot(res.t, sig["vehicle_a"], label="15-DOF")
    axes[4].plot(res.t, 1e3 * res[f"sync{k_on}.s"], label=f"sync {k_on} sleeve")
    axes[4].plot(res.t, res[f"sync{k_on}.tau_cone"], label=f"sync {k_on} cone torque [N m]")
    if res4 is not None:
        axes[0].plot(res4.t, res4["engine.w"], "--", label="engine (4-DOF)")
        axes[1].plot(res4.t, -res4["clutch1.tau"], "--", label="clutch 1 (4-DOF)")
        axes[1].plot(res4.t, -res4["clutch2.tau"], "--", label="clutch 2 (4-DOF)")
        axes[2].plot(res4.t, -res4["driveline.tau"], "--", label="4-DOF")
        axes[3].plot(res4.t, res4["vehicle.a"], "--", label="4-DOF")
    for ax, lab in zip(axes, ("speed [rad/s]", "clutch torque, drive +ve [N m]", "output torque [N m]",
                              "vehicle acceleration [m/s^2]", "sleeve travel [mm] / cone torque")):
        ax.set_ylabel(lab)
        ax.grid(True)
        ax.legend(fontsize=6)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    png = out / f"{stem}.png"
    fig.savefig(png, dpi=80)
    plt.close(fig)
    text += [f"![{stem}]({png.name})", ""]
    path = out / f"{stem}.md"
    path.write_text("\n".join(text), encoding="utf-8")
    return path


def _oil_degC(res) -> str:
    from acausal.models.params.drag import PLACEHOLDER_DRAG
    T = (getattr(res, "scenario", None) or {}).get("T_oil") or PLACEHOLDER_DRAG.T_oil
    return f"{T - 273.15:.0f}"


def _markdown(columns):
    from acausal.analysis.shift_quality import markdown_table
    return markdown_table(columns)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Shift transients in the 15-DOF DCT powertrain: simulate and report")
    ap.add_argument("--scenario", default="combined", help=f"one of {', '.join(SCENARIOS)} (default combined)")
    ap.add_argument("--shift", default="3-4", help=f"one of {', '.join(SHIFTS)} (default 3-4)")
    ap.add_argument("--sync-actuation", default="hydraulic", help=f"one of {', '.join(SYNC_ACTUATIONS)}")
    ap.add_argument("--throttle", type=float, default=0.5)
    ap.add_argument("--mesh-loads", default="transmitted", help=f"one of {', '.join(MESH_LOADS)}: the mesh "
                    "loads of the report's run (the report compares it with the other)")
    ap.add_argument("--T-oil", type=float, default=None, help="oil temperature of the drag elements [K] "
                                                              "(default 353.15)")
    ap.add_argument("--backlash", type=float, default=None, metavar="SCALE",
                    help="also run with mesh backlash of SCALE x the record's nominal and report it against the "
                         "run without (scenarios shift, combined)")
    ap.add_argument("--dog-backlash", type=float, default=None, metavar="SCALE",
                    help="dog-tooth backlash of SCALE x the record's nominal in both synchronisers in that run "
                         "(with or without --backlash; scenarios shift, combined)")
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    try:
        _check(args.scenario, args.shift, args.sync_actuation, args.throttle)
        _check_backlash(args.backlash)
        _check_backlash(args.dog_backlash, "dog_backlash")
        for opt, val in (("--backlash", args.backlash), ("--dog-backlash", args.dog_backlash)):
            if val is not None and args.scenario == "preselect":
                raise ModelError(f"dct_shift_15dof: {opt} needs scenario 'shift' or 'combined'",
                                 hint="the backlash section compares shift-quality metrics")
        _check_drag(True, args.T_oil)
        _check_mesh_loads(args.mesh_loads, True)
    except (ModelError, ParameterError) as exc:
        ap.error(str(exc))
    t0 = time.perf_counter()
    path = report(args.scenario, args.shift, args.out, sync_actuation=args.sync_actuation, throttle=args.throttle,
                  mesh_loads=args.mesh_loads,
                  T_oil=args.T_oil, backlash=args.backlash, dog_backlash=args.dog_backlash)
    text = path.read_text(encoding="utf-8")
    line = next((ln for ln in text.splitlines() if ln.startswith("Real-time factor")), "")
    print(f"{path}\n{line}\n(total {time.perf_counter() - t0:.1f} s with compilation and the 4-DOF run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
