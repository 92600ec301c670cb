"""DCT driveline in a fixed gear: engine, dual mass flywheel, locked clutch, gear, final drive, half shafts,
tyres and vehicle, with a throttle tip-in.

    engine_torque -> engine ==(dmf)== clutch_drum/input_shaft ==(input_shaft)== gear -> output
        -> final_drive ==(half_shaft)== wheels ==(tyre)== vehicle

The engaged clutch is locked (rigid); the clutch-to-clutch shift with friction modes uses the hybrid
components. All numbers come from the transmission record `acausal.models.params.transmission`
(placeholders: FOUND public MathWorks values and INFERRED magnitudes, NOT the thesis' tables).
"""

from __future__ import annotations

import acausal as ac
from acausal.library.blocks import Ramp
from acausal.library.rotational import IdealGear, Inertia, SpringDamper, Torque
from acausal.models.params.transmission import TRANSMISSION, Transmission

# RK45, not BDF: the model is not stiff at this rtol; in `python benchmarks/run_settings.py --models dct_driveline`
# RK45 takes a third of BDF's steps (1329 against 4089) with a 13x smaller end-state error (6.0e-7 against 7.8e-6
# of a tight reference) in a third of the time
RUN = dict(t_end=2.0, rtol=1e-7, method="RK45", max_step=2e-3,
           x0={"vehicle.w": 10.0 / TRANSMISSION.vehicle.tyre_radius},
           plot=[["engine.w", "input_shaft_inertia.w"], ["half_shaft.tau", "dmf.tau"], ["vehicle.w"]])


def model(*, gear: int = 3, tip_in_torque: float = 150.0, tip_in_time: float = 0.2, ramp: float = 0.05,
          tr: Transmission = TRANSMISSION) -> ac.Model:
    """The driveline in `gear` (1..6), engine torque ramping to `tip_in_torque` from `tip_in_time`."""
    gb, v = tr.gearbox, tr.vehicle
    ratio = gb.ratio(gear)
    m = ac.Model(f"dct_driveline_gear{gear}")
    throttle = m.add(Ramp("throttle", height=tip_in_torque, duration=ramp, start_time=tip_in_time))
    src = m.add(Torque("engine_torque"))
    engine = m.add(Inertia("engine", J=tr.J_engine_side))
    dmf = m.add(SpringDamper("dmf", c=tr.dmf.c, d=tr.dmf.d))
    drum = m.add(Inertia("input_shaft_inertia", J=tr.J_drum_side + tr.clutches.J_hub
                                   + (gb.J_input_odd if gear % 2 else gb.J_input_even)))
    shaft = m.add(SpringDamper("input_shaft", c=gb.c_input_shaft, d=gb.d_input_shaft))
    gear_in = m.add(Inertia("gear_inertia", J=2 * gb.J_gear))
    box = m.add(IdealGear("gearbox", ratio=ratio))
    output = m.add(Inertia("output_shaft", J=gb.J_output + tr.synchronisers.J_hub))
    fd = m.add(IdealGear("final_drive", ratio=gb.final_drive))
    diff = m.add(Inertia("differential", J=gb.J_differential + 2 * gb.J_side_gear))
    half = m.add(SpringDamper("half_shaft", c=2 * gb.c_half_shaft, d=2 * gb.d_half_shaft))
    wheels = m.add(Inertia("wheels", J=2 * (v.J_tyre + v.J_wheel_hub)))
    tyre = m.add(SpringDamper("tyre", c=2 * v.c_tyre, d=2 * v.d_tyre))
    vehicle = m.add(Inertia("vehicle", J=v.J))
    m.connect(throttle.y, src.tau)
    m.connect(src.flange, engine.flange_a)
    m.connect(engine.flange_b, dmf.flange_a)
    m.connect(dmf.flange_b, drum.flange_a)
    m.connect(drum.flange_b, shaft.flange_a)
    m.connect(shaft.flange_b, gear_in.flange_a)
    m.connect(gear_in.flange_b, box.flange_a)
    m.connect(box.flange_b, output.flange_a)
    m.connect(output.flange_b, fd.flange_a)
    m.connect(fd.flange_b, diff.flange_a)
    m.connect(diff.flange_b, half.flange_a)
    m.connect(half.flange_b, wheels.flange_a)
    m.connect(wheels.flange_b, tyre.flange_a)
    m.connect(tyre.flange_b, vehicle.flange_a)
    return m
