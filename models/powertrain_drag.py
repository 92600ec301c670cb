"""Drag of the DCT powertrain models (Walker thesis 5.5.1): the drag record's elements added to a built model.

`acausal.models.dct_powertrain_15dof.model(state, drag=True)` (the default) calls `add_drag` with the tangent
damping; `drag=False` builds the model without it (as `modal_with_drag` does for its reference). The
structural dampers of the springs (material damping, transmission record) are never touched.

`add_drag(m, state)` adds the drag of `acausal.models.params.drag.PLACEHOLDER_DRAG` (bearings, mesh friction,
churning, the open clutch, the nested input shafts) to an already built 15-DOF model
(`acausal.models.dct_powertrain_15dof.model(state=...)`) by component name, in one of two forms:

* ``linearised=True`` (for `linearize` / `modal_analysis`): every element becomes a `LinearisedDrag`, a linear
  damper tau = d * w_rel between the body the element acts on and its reference (the housing, or a second body),
  with d the element's equivalent viscous damping at the state's operating point (dct_physics.md section 5.6):
  the tangent d(tau)/d(w_rel) (default) or the secant tau/w_rel;
* ``linearised=False`` (for simulation): the nonlinear elements of `acausal.library.drag` themselves, with the
  oil temperature a run-time parameter (`params={"drag_clutch2_drag.T_oil": 313.15}`), the loaded meshes at the
  state's loads; or, for the meshes given in ``load_signals`` (mesh name -> (torque Output, factor)),
  `GearMeshFrictionTransmitted` elements whose load is that signal during the run (the 15-DOF shift model's
  mesh_loads='transmitted').

Which damping the modal models use. The tangent is the linearisation of the nonlinear drag: small vibrations
about the operating point see d(tau)/d(w_rel), so it is what the stability and the decay of the modes depend on,
and it is the default. Where a drag falls with speed its tangent is negative: the open wet clutch above its
critical slip (the film ruptures, `WetClutchDrag`), and the tooth friction of a mesh at constant load (the
friction coefficient falls with the sliding speed, `GearMeshFriction`). Such a damper feeds energy into the
vibration; `add_drag` keeps it (negative values are part of the physics, and the modal analysis shows whether
the mode stays stable) and marks it in the table (column `negative`); the secant tau/w_rel >= 0 is the option
``damping="secant"`` (the energy-equivalent damping of the steady drag, never negative, used by Walker's kind
of linear model when only the drag loss is known).

Elements spanning a rigid connection of the state (the stuck clutch, the needle bearings of the gears the
synchronisers hold: `params.drag.locked_elements`) turn at w_rel = 0, where the tangent is only the element's
regularisation (w_small): they are left out and listed with `added = False`.

Body map of the 15-DOF model (`BODY_MAP_15DOF`, the drag record's bodies -> the model's inertias; checked
against the rigid-body mode of the model in the tests): drum -> clutch_drum, hub1/hub2 -> hub1/hub2, input_odd
-> pinions1 and input_even -> pinions2 (the input shafts' gear-carrying inertias), output1 -> pinion1 and
output2 -> pinion2 (the output shafts' final-drive pinions), carrier -> carrier, gear1..gear6 -> gear1..gear6,
housing -> a `Fixed` added as `drag_housing`.

PLACEHOLDER DATA: every drag element is the INFERRED placeholder of `acausal.models.params.drag` (docs/drag.md).

    python -m acausal.models.powertrain_drag --out docs/drag_modal    # modal reports with and without drag
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import acausal as ac
from acausal import Eq, Parameter, Variable, der
from acausal.errors import ModelError
from acausal.library.drag import GearMeshFriction, GearMeshFrictionTransmitted
from acausal.library.rotational import Fixed, Inertia
from acausal.library.rotational.interfaces import PartialCompliant
from acausal.models.params.drag import (PLACEHOLDER_DRAG, DCTDrag, MeshSpec, damping_tables,
                                        state_operating_point)
from acausal.models.params.transmission import TRANSMISSION, Transmission

#: The drag record's bodies (acausal.models.params.drag.BODIES) -> inertias of dct_powertrain_15dof.
BODY_MAP_15DOF = {"drum": "clutch_drum", "hub1": "hub1", "hub2": "hub2", "input_odd": "pinions1",
                  "input_even": "pinions2", "output1": "pinion1", "output2": "pinion2", "carrier": "carrier",
                  **{f"gear{g}": f"gear{g}" for g in range(1, 7)}, "housing": None}

DAMPING = ("tangent", "secant")
PREFIX = "drag_"
HOUSING = "drag_housing"


class LinearisedDrag(PartialCompliant):
    """A drag element linearised at an operating point: tau = d * w_rel, w_rel = der(flange_b.phi - flange_a.phi).

    Unlike `Damper`, d may be negative (the tangent of a drag that falls with speed, see the module docstring).
    flange_b is the body the drag acts on, flange_a its reference (housing or a second body).
    """

    d = Parameter(unit="N*m*s/rad", doc="Equivalent viscous damping (tangent or secant; may be negative)",
                  role="damping")
    w_rel = Variable(unit="rad/s", doc="Relative speed (= der(phi_rel))")
    loss_power = Variable(unit="W", doc="Power taken from the bodies (= tau*w_rel; negative if d < 0)")

    def equations(self):
        return [*super().equations(), Eq(self.w_rel, der(self.phi_rel)), Eq(self.tau, self.d * self.w_rel),
                Eq(self.loss_power, self.tau * self.w_rel)]


def _check_options(damping, body_map, m):
    if damping not in DAMPING:
        raise ModelError(f"add_drag: damping = {damping!r} is not one of {', '.join(DAMPING)}",
                         hint="'tangent' (d(tau)/d(w_rel), the linearisation) or 'secant' (tau/w_rel >= 0)")
    present = sorted(n for n in m.components if n.startswith(PREFIX))
    if present:
        raise ModelError(f"add_drag: model '{m.name}' already has drag components ({', '.join(present[:3])}"
                         f"{', ...' if len(present) > 3 else ''})",
                         hint="dct_powertrain_15dof.model() includes the linearised drag by default: build it "
                              "with drag=False before calling add_drag")
    problems = []
    for body, comp in body_map.items():
        if comp is None:
            continue
        c = m.components.get(comp)
        if c is None:
            problems.append(f"body {body!r} -> component {comp!r}: the model has no such component")
        elif not isinstance(c, Inertia):
            problems.append(f"body {body!r} -> component {comp!r} is a {type(c).__name__}, not an Inertia")
    if problems:
        raise ModelError(f"add_drag: {len(problems)} problem(s) with the body map of model '{m.name}'",
                         problems=problems, hint="pass body_map={record body: inertia name} for this model "
                                                 "(BODY_MAP_15DOF fits dct_powertrain_15dof)")


def _check_load_signals(signals: dict, linearised: bool, record: DCTDrag):
    if not signals:
        return
    if linearised:
        raise ModelError("add_drag: load_signals needs linearised=False (a linearised mesh is a damper at the "
                         "state's constant load)",
                         hint="pass linearised=False for simulation, or leave load_signals out")
    meshes = [s.name for s in record.meshes]
    problems = [f"{n!r} is not a mesh of the drag record" for n in signals if n not in meshes]
    for n, v in signals.items():
        if not (isinstance(v, tuple) and len(v) == 2 and isinstance(v[1], (int, float)) and math.isfinite(v[1])):
            problems.append(f"{n!r}: {v!r} is not a (signal, k_in) pair with a finite number k_in")
    if problems:
        raise ModelError(f"add_drag: {len(problems)} problem(s) with load_signals", problems=problems,
                         hint=f"mesh name -> (torque Output, factor k_in); meshes: {', '.join(meshes)}")


def drag_table(state: str, *, record: DCTDrag = PLACEHOLDER_DRAG, T_oil: float | None = None,
               engine_speed: float | None = None, damping: str = "tangent", body_map: dict | None = None,
               tr: Transmission = TRANSMISSION):
    """The linearised drag of every element of `record` in a 15-DOF shift state, as a pandas DataFrame.

    Columns (index: element): kind, body, against (record bodies), component, against_component (the model's
    inertias, None = housing), w_rel [rad/s], tau [N*m], loss_power [W], c_tangent, c_secant, d (the damping
    used, per `damping`) [N*m*s/rad], negative (d < 0), added (False for elements spanning a rigid connection).
    """
    if damping not in DAMPING:
        raise ModelError(f"drag_table: damping = {damping!r} is not one of {', '.join(DAMPING)}",
                         hint="'tangent' (d(tau)/d(w_rel)) or 'secant' (tau/w_rel)")
    bm = BODY_MAP_15DOF if body_map is None else body_map
    t = damping_tables([state], record=record, p=tr, engine_speed=engine_speed, T_oil=T_oil).droplevel("state")
    missing = sorted({b for b in (*t["body"], *t["against"]) if b not in bm})
    if missing:
        raise ModelError(f"drag_table: the body map has no entry for {', '.join(missing)}",
                         hint=f"map every record body: {', '.join(sorted(set(t['body']) | set(t['against'])))}")
    t.insert(3, "component", [bm[b] for b in t["body"]])
    t.insert(4, "against_component", [bm[b] for b in t["against"]])
    t["d"] = t["c_tangent"] if damping == "tangent" else t["c_secant"]
    t["added"] = ~t["locked"]
    t["d"] = t["d"].where(t["added"], 0.0)
    t["negative"] = t["d"] < 0
    return t.drop(columns=["locked"])


def add_drag(m: ac.Model, state: str, *, T_oil: float | None = None, linearised: bool = True,
             damping: str = "tangent", record: DCTDrag = PLACEHOLDER_DRAG, engine_speed: float | None = None,
             body_map: dict | None = None, tr: Transmission = TRANSMISSION, load_signals: dict | None = None):
    """Add the drag of `record` to a built powertrain model (by component name); return the drag table.

    Parameters
    ----------
    m : Model
        A built model holding the inertias of `body_map` (default: `BODY_MAP_15DOF`, the 15-DOF model).
    state : str
        The model's shift state ('3rd_c1_sync2_4th'): the operating point (body speeds, mesh loads) and which
        elements are locked.
    T_oil : float, optional
        Oil temperature [K] (default: the record's, 80 degC). Linearised: the temperature of the linearisation;
        nonlinear: the default of every element's run-time parameter T_oil.
    linearised : bool
        True: one `LinearisedDrag` per element (name 'drag_<element>'), for modal analysis. False: the nonlinear
        elements of acausal.library.drag (same names), for simulation.
    damping : str
        'tangent' (default, d(tau)/d(w_rel) at the operating point) or 'secant' (tau/w_rel); linearised only.
    record : DCTDrag
        The drag elements (PLACEHOLDER by default).
    engine_speed : float, optional
        Engine speed [rad/s] of the operating point (default: the record's, 2000 rpm).
    body_map : dict, optional
        Record body -> inertia name in `m` (None: housing).
    tr : Transmission
        Gear ratios and engine torque of the operating point.
    load_signals : dict, optional
        Mesh element name -> (torque signal, k_in): these meshes become `GearMeshFrictionTransmitted`, their
        load the signal (an Output of the model, e.g. a synchroniser's `tau_transmitted`) times k_in, floored
        at the mesh's idle torque T_idle (nonlinear only). The other meshes keep the state's constant loads.

    Returns
    -------
    pandas.DataFrame
        `drag_table` of the state (what was added, with which damping; negative values marked).
    """
    bm = BODY_MAP_15DOF if body_map is None else body_map
    _check_options(damping, bm, m)
    signals = dict(load_signals or {})
    _check_load_signals(signals, linearised, record)
    table = drag_table(state, record=record, T_oil=T_oil, engine_speed=engine_speed, damping=damping,
                       body_map=bm, tr=tr)
    housing = None

    def flange_of(comp):
        nonlocal housing
        if not isinstance(comp, str):                    # None (NaN in the table): the housing
            if housing is None:
                housing = m.components.get(HOUSING) or m.add(Fixed(HOUSING))
            return housing.flange
        return m.components[comp].flange_b

    if linearised:
        for name, row in table.iterrows():
            if not row["added"]:
                continue
            e = m.add(LinearisedDrag(PREFIX + name, d=float(row["d"])))
            m.connect(flange_of(row["against_component"]), e.flange_a)
            m.connect(e.flange_b, flange_of(row["component"]))
        return table
    _, loads = state_operating_point(state, record=record, p=tr, engine_speed=engine_speed)
    T = record.T_oil if T_oil is None else float(T_oil)
    rec = record
    specs = rec.specs()
    elements = rec.elements()
    for name, row in table.iterrows():
        s = specs[name]
        if isinstance(s, MeshSpec) and name in signals:
            e = GearMeshFrictionTransmitted(PREFIX + name, r_w=s.r_w, b=s.b, T_idle=s.T_idle,
                                            k_in=float(signals[name][1]), oil=rec.oil, T_oil=T)
        elif isinstance(s, MeshSpec) and name in loads:
            e = GearMeshFriction(PREFIX + name, r_w=s.r_w, b=s.b, T_load=loads[name]["T_load"], oil=rec.oil, T_oil=T)
        else:
            proto = elements[name]
            kw = {k: proto.value(k) for k in proto.declarations(Parameter)}
            kw["T_oil"] = T
            opts = {"use_support": True} if getattr(proto, "use_support", False) else {}
            e = type(proto)(PREFIX + name, **opts, **kw)
        e = m.add(e)
        if name in signals:
            m.connect(signals[name][0], e.T_in)
        body = flange_of(row["component"])
        against = row["against_component"] if isinstance(row["against_component"], str) else None
        if hasattr(e, "flange_a"):                       # between two flanges: flange_a the reference
            m.connect(flange_of(against), e.flange_a)
            m.connect(e.flange_b, body)
        else:
            m.connect(e.flange, body)
            if against is not None:
                m.connect(e.support, flange_of(against))
    return table


def drag_components(table) -> list:
    """Names of the components `add_drag` added for a drag table."""
    return [PREFIX + n for n, r in table.iterrows() if r["added"]]


# -- modal analysis with and without the drag ------------------------------------------------------------------------
def decay_ratio(zeta: float) -> float:
    """Amplitude ratio of successive peaks of a damped mode, exp(-2 pi zeta / sqrt(1 - zeta**2)) (NaN if zeta >= 1)."""
    if not zeta < 1.0 or math.isnan(zeta):
        return math.nan
    return math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta ** 2))


def modal_with_drag(state: str, *, T_oil: float | None = None, damping: str = "tangent",
                    record: DCTDrag = PLACEHOLDER_DRAG, tr: Transmission = TRANSMISSION):
    """Modal analysis of the 15-DOF model in `state` without and with the linearised drag.

    Returns (plain, with_drag, table, comparison): the two ModalAnalysis, the drag table and
    `acausal.analysis.modal.compare([plain, with_drag])` (modes paired by shape)."""
    from acausal.analysis.modal import compare
    from acausal.models import dct_powertrain_15dof as d15
    out = []
    table = None
    for with_drag in (False, True):
        m = d15.model(state=state, tr=tr, drag=False)
        if with_drag:
            table = add_drag(m, state, T_oil=T_oil, damping=damping, record=record, tr=tr)
        cm = ac.compile_model(m)
        lin = ac.linearize(cm, modes=d15.modes_of(state), inputs=["engine_torque.tau"], outputs=["vehicle.w"])
        out.append(ac.modal_analysis(lin))
    return out[0], out[1], table, compare(out, ["no drag", "drag"])


def drag_markdown(table) -> str:
    """The drag table as Markdown: element, body (model component), speed, equivalent viscous damping."""
    lines = ["| element | kind | acts on | against | w_rel [rad/s] | tau [N m] | c_tangent [N m s/rad] | "
             "c_secant [N m s/rad] | used d [N m s/rad] | note |", "|---|---|---|---|---:|---:|---:|---:|---:|---|"]
    for name, r in table.iterrows():
        note = ("left out (rigid connection in this state)" if not r["added"]
                else "NEGATIVE (drag falls with speed)" if r["negative"] else "")
        sec = "" if math.isnan(r["c_secant"]) else f"{r['c_secant']:.4g}"
        ref = r["against_component"] if isinstance(r["against_component"], str) else "housing"
        lines.append(f"| {name} | {r['kind']} | {r['component']} | {ref} | "
                     f"{r['w_rel']:.4g} | {r['tau']:.4g} | {r['c_tangent']:.4g} | {sec} | {r['d']:.4g} | {note} |")
    return "\n".join(lines)


def comparison_markdown(cmp) -> str:
    """Frequencies, damping ratios and decay ratios per cycle of the paired modes without and with drag."""
    lines = ["| mode | f no drag [Hz] | f drag [Hz] | df [%] | zeta no drag | zeta drag | decay ratio no drag | "
             "decay ratio drag | MAC |", "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in cmp.rows:
        f0, f1 = r["f_hz"]
        z0, z1 = r["zeta"]
        df = 100 * (f1 - f0) / f0 if f0 else math.nan
        lines.append(f"| {r['index'][0]} | {f0:.4g} | {f1:.4g} | {df:+.3f} | {z0:.4g} | {z1:.4g} | "
                     f"{decay_ratio(z0):.4g} | {decay_ratio(z1):.4g} | {r['mac'][1]:.3f} |")
    return "\n".join(lines)


def report(out: str | Path, states=None, *, T_oil: float | None = None, damping: str = "tangent") -> list:
    """Write `<out>/<state>_drag.md` per 15-DOF state: the drag table and the modes without and with drag."""
    from acausal.models import dct_powertrain_15dof as d15
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for state in (d15.STATES if states is None else states):
        plain, drag, table, cmp = modal_with_drag(state, T_oil=T_oil, damping=damping)
        T = PLACEHOLDER_DRAG.T_oil if T_oil is None else T_oil
        rpm = PLACEHOLDER_DRAG.engine_speed * 30 / math.pi
        text = [f"# 15-DOF powertrain `{state}` with linearised drag damping", "",
                "PLACEHOLDER DATA: the drag elements of acausal.models.params.drag (INFERRED sizes, docs/drag.md) "
                "and the transmission record (FOUND MathWorks values and INFERRED magnitudes). Not the thesis' "
                "Tables 5.1/5.2 or 8.4/8.5 (MISSING).", "",
                f"Generated by `python -m acausal.models.powertrain_drag`. Operating point: engine {rpm:.0f} rpm, "
                f"oil at {T - 273.15:.0f} degC; damping = {damping} (`add_drag`, acausal.models.powertrain_drag). "
                "Each element is a linear damper between the body it acts on and its reference; the structural "
                "dampers of the springs (placeholder d values of the transmission record) are unchanged. 'With drag' "
                "is the default model `dct_powertrain_15dof.model(state)` (drag=True: tangent damping at this "
                "operating point; the free-vibration reports docs/modal use it); 'no drag' is drag=False.", "",
                "## Drag elements: equivalent viscous damping", "", drag_markdown(table), "",
                f"Total drag power at the operating point: {table.loc[table['added'], 'loss_power'].sum():.1f} W.",
                "", "## Modes without and with the drag damping (paired by shape, MAC)", "",
                "decay ratio = amplitude ratio of successive peaks, exp(-2 pi zeta / sqrt(1 - zeta^2)).", "",
                comparison_markdown(cmp), "", *_report_4dof(state, T_oil, damping)]
        path = out / f"{state}_drag.md"
        path.write_text("\n".join(text), encoding="utf-8")
        paths.append(path)
    return paths


def _report_4dof(state, T_oil, damping) -> list:
    """Markdown lines: the 4-DOF model of the state with the reflected drag (dct_powertrain_4dof.drag_damping)."""
    from acausal.analysis.modal import compare
    from acausal.models import dct_powertrain_4dof as d4
    from acausal.models import dct_powertrain_15dof as d15
    st = d15.parse_state(state)
    if st.sync1 is None or st.sync2 is None:
        return []
    p = d4.reduced_4dof(TRANSMISSION, gear_odd=st.sync1, gear_even=st.sync2)
    t = d4.drag_damping(p, st.clutch, T_oil=T_oil, damping=damping)
    mas = [ac.modal_analysis(ac.linearize(ac.compile_model(d4.model(p=p, engaged=st.clutch, drag=dr, T_oil=T_oil,
                                                                    name=f"dct_4dof_{st.label}")),
                                          modes=d4.modes_of(st.clutch))) for dr in (False, damping)]
    lines = ["## The 4-DOF model of this state with the reflected drag", "",
             "`dct_powertrain_4dof.model(drag=...)`: each element's damping d reflected to the 4-DOF body it moves, "
             "d4 = f**2 d for a body turning at f x the 4-DOF inertia's speed (`drag_damping`).", "",
             "| element | 15-DOF body | against | d [N m s/rad] | 4-DOF body | against | d4 [N m s/rad] |",
             "|---|---|---|---:|---|---|---:|"]
    for name, r in t.iterrows():
        ag = r["against4"] if isinstance(r["against4"], str) else "housing"
        lines.append(f"| {name} | {r['body']} | {r['against']} | {r['d']:.4g} | {r['body4']} | {ag} | {r['d4']:.4g} |")
    lines += ["", comparison_markdown(compare(mas, ["no drag", "drag"])), ""]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m acausal.models.powertrain_drag",
                                 description="15-DOF modal reports with linearised drag damping (placeholder data)")
    ap.add_argument("--out", default="out_powertrain_drag")
    ap.add_argument("--damping", choices=DAMPING, default="tangent")
    ap.add_argument("--T-oil", type=float, default=None, help="oil temperature [K] (default 353.15)")
    args = ap.parse_args(argv)
    for p in report(args.out, T_oil=args.T_oil, damping=args.damping):
        print(p)
    return 0


__all__ = ["add_drag", "drag_table", "drag_components", "LinearisedDrag", "BODY_MAP_15DOF", "DAMPING",
           "modal_with_drag", "decay_ratio", "drag_markdown", "comparison_markdown", "report"]


if __name__ == "__main__":
    sys.exit(main())
