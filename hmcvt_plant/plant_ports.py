"""The plant's model choice and its ports: every input and output, declared once."""

from dataclasses import fields

from hmcvt_plant.run_metrics import RunMetrics
from hmcvt_ports import Coded, Port, Ports

__all__ = [
    "APPLY_PRESSURE",
    "CLUTCH_START",
    "METRIC_OUTPUTS",
    "MODELS",
    "MODEL_PARAMETER",
    "PORTS",
    "PlantModel",
]

#: Apply pressure of both clutches that holds them locked under the heaviest study start
#: (+20 % drawbar pull, mass x 1.2): the start value of ``c0_pressure_cmd`` [Pa].
APPLY_PRESSURE = 2.0e6
#: Largest clutch pressure command the valves give [Pa].
_MAX_PRESSURE = 4.0e6


class PlantModel(Coded):
    """The plant models; FMU parameter ``plant_model`` is the code."""

    PHYSICAL = 0  #: the full nonlinear model, :class:`PhysicalPlant`
    IDENTIFIED = 1  #: the third-order identified model, :class:`IdentifiedPlant`


#: Plant model names in code order (``Plant(p, model=...)``, the ``model`` of each class).
MODELS = PlantModel.names()

#: The FMU parameter that selects the model (a :class:`PlantModel` code).
MODEL_PARAMETER = Port(
    "plant_model",
    "parameter",
    "Model: 0 physical, 1 identified (identified_* coefficients, default eq. 9)",
    kind=int,
    start=PlantModel.PHYSICAL.value,
    min=min(PlantModel).value,
    max=max(PlantModel).value,
)

#: Inputs and outputs of both models (SI); the only place that names them. The ports of the
#: shift (issue 19) follow those of HM0, and the start's running metrics (issue 20) follow
#: those, so the value references of earlier ports stay.
PORTS = Ports(
    Port(
        "pedal",
        "input",
        "Accelerator pedal opening",
        start=0.6,
        min=0.0,
        max=1.0,
        reference=((0.0, 0.6), (1.0, 0.6), (3.0, 0.7), (10.0, 0.7)),
    ),
    Port(
        "sigma_cmd",
        "input",
        "Commanded pump displacement ratio (HM0: 0 to 1; HM1: back from 1 towards -1)",
        start=0.5,
        min=-1.0,
        max=1.0,
        reference=((0.0, 0.0), (1.0, 0.0), (5.5, 1.0), (10.0, 1.0)),
    ),
    Port("engine_speed", "output", "Engine crankshaft speed", "rad/s"),
    Port("engine_speed_target", "output", "Governed engine target speed for the pedal", "rad/s"),
    Port("output_speed", "output", "Transmission output shaft speed", "rad/s"),
    Port("motor_speed", "output", "Hydraulic motor shaft speed", "rad/s"),
    Port("speed_ratio", "output", "Speed ratio output/engine"),
    Port("sigma", "output", "Pump displacement ratio (after the actuator lag)"),
    Port("pressure_difference", "output", "High minus low loop pressure", "Pa"),
    Port("pump_flow", "output", "Pump geometric flow", "m3/s"),
    Port("motor_flow", "output", "Motor geometric flow", "m3/s"),
    Port("leakage_flow", "output", "Laminar leakage flow", "m3/s"),
    Port("engine_torque", "output", "Engine torque", "N.m"),
    Port("pump_torque", "output", "Pump shaft torque", "N.m"),
    Port("vehicle_speed", "output", "Tractor forward speed", "m/s"),
    Port("vehicle_acceleration", "output", "Tractor acceleration", "m/s2"),
    Port("vehicle_jerk", "output", "Tractor jerk", "m/s3"),
    Port(
        "drawbar_pull",
        "output",
        "Drawbar pull: vehicle_drawbar_force plus the draft rise at the travelled distance",
        "N",
    ),
    Port("hm0_end_speed_ratio", "output", "Speed ratio reached at sigma = 1 (end of HM0)"),
    Port(
        "c0_pressure_cmd",
        "input",
        "Commanded apply pressure of clutch c0 (start: applied, HM0)",
        "Pa",
        start=APPLY_PRESSURE,
        min=0.0,
        max=_MAX_PRESSURE,
        reference=((0.0, APPLY_PRESSURE), (7.0, APPLY_PRESSURE), (7.6, 0.0), (10.0, 0.0)),
    ),
    Port(
        "c1_pressure_cmd",
        "input",
        "Commanded apply pressure of clutch c1 (start: 0, open)",
        "Pa",
        start=0.0,
        min=0.0,
        max=_MAX_PRESSURE,
        reference=(
            (0.0, 0.0),
            (6.0, 0.0),
            (6.02, 0.6e6),
            (6.5, 1.0e6),
            (7.6, 2.0e6),
            (10.0, 2.0e6),
        ),
    ),
    Port("c0_pressure", "output", "Piston pressure of c0 (dead time and fill lag)", "Pa"),
    Port("c1_pressure", "output", "Piston pressure of c1 (dead time and fill lag)", "Pa"),
    Port(
        "c0_slip_speed",
        "output",
        "Slip of c0 at the output shaft, input minus output half (0 while locked)",
        "rad/s",
    ),
    Port(
        "c1_slip_speed",
        "output",
        "Slip of c1 at the output shaft, carrier minus output half (0 while locked)",
        "rad/s",
    ),
    Port("c0_torque", "output", "Torque c0 transmits, at the output shaft", "N.m"),
    Port("c1_torque", "output", "Torque c1 transmits, at the output shaft", "N.m"),
    Port("output_torque", "output", "Torque driving the output shaft (c0 + c1)", "N.m"),
    Port("c0_locked", "output", "Clutch c0 locked (no slip)", kind=bool),
    Port("c1_locked", "output", "Clutch c1 locked (no slip)", kind=bool),
    Port(
        "transmission_range",
        "output",
        "Range: 0 HM0 (c0 carries the drive), 1 HM1 (c1 locked, c0 without capacity)",
        kind=int,
    ),
    Port("slip_energy_c0", "output", "Energy dissipated in c0 since the start", "J"),
    Port("slip_energy_c1", "output", "Energy dissipated in c1 since the start", "J"),
    Port("peak_acceleration", "output", "Largest vehicle acceleration so far", "m/s2"),
    Port(
        "shift_start_time",
        "output",
        "Shift start: c1 pressure through its kiss point (-1 before)",
        "s",
    ),
    Port(
        "shift_end_time",
        "output",
        "Shift end: c1 locked with c0 without capacity (-1 before)",
        "s",
    ),
    Port("shift_start_output_torque", "output", "Output torque at the shift start", "N.m"),
    Port("shift_min_output_torque", "output", "Smallest output torque in the shift", "N.m"),
    Port("shift_start_engine_speed", "output", "Engine speed at the shift start", "rad/s"),
    Port("shift_min_engine_speed", "output", "Smallest engine speed in the shift", "rad/s"),
    Port(
        "shift_peak_jerk",
        "output",
        "Largest |jerk| of the continuous dynamics in the shift (steps excluded)",
        "m/s3",
    ),
    Port(
        "shift_peak_acceleration_step",
        "output",
        "Largest acceleration jump at a clutch or motion event in the shift",
        "m/s2",
    ),
    Port("peak_pressure_difference", "output", "Largest |p_H - p_L| so far", "Pa"),
    Port("breakaway_time", "output", "First vehicle breakaway (-1 before)", "s"),
    Port(
        "c1_command_time",
        "output",
        "End of the start: c1_pressure_cmd first leaves its start value (-1 before)",
        "s",
    ),
    Port(
        "c1_command_engine_speed",
        "output",
        "Engine speed at c1_command_time (0 before)",
        "rad/s",
    ),
    Port(
        "start_min_engine_speed",
        "output",
        "Smallest engine speed in the start (until c1_command_time)",
        "rad/s",
    ),
    Port(
        "start_min_engine_speed_time",
        "output",
        "Instant of start_min_engine_speed",
        "s",
    ),
    Port(
        "start_peak_jerk",
        "output",
        "Largest |vehicle_jerk| in the start (until c1_command_time)",
        "m/s3",
    ),
)

#: The clutch commands at their start values (c0 applied, c1 open): today's HM0 plant.
CLUTCH_START = {q.name: q.start for q in (PORTS.c0_pressure_cmd, PORTS.c1_pressure_cmd)}

#: The outputs that report the running metrics (:class:`hmcvt_plant.run_metrics.RunMetrics`),
#: in port order: extrema and located instants, the same at every communication step.
METRIC_OUTPUTS = tuple(n for n in PORTS.output_names if n in {f.name for f in fields(RunMetrics)})
