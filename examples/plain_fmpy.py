"""The study's three FMUs wired with plain fmpy (FMU2Slave), without our master.

Usage: ``python examples/plain_fmpy.py [FMU_DIR] [PEDAL] [OUT.csv]`` (FMUs from
``hmcvt build-fmus``). Each 5 ms step: pedal.do_step; every control period (the
controller FMU's ``control_sample_period``, 60 ms by default) the controller reads the
pedal now and the plant from t (engine speeds, speed ratio, c1's slip) and steps; the plant
reads the pedal, sigma_cmd and the two clutch pressure commands and steps
(docs/conventions.md). Value references are looked up by name.
"""

import sys
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

H_NS, STOP_NS = 5_000_000, 30_000_000_000  # integer nanoseconds


def control_period_ns(fmu_dir):
    """Return the controller FMU's default ``control_sample_period`` in nanoseconds."""
    md = read_model_description(str(Path(fmu_dir) / "FuzzyStartController.fmu"))
    (period,) = (v.start for v in md.modelVariables if v.name == "control_sample_period")
    return round(float(period) * 1e9)


def load(fmu_dir, model, instance, parameters):
    """Instantiate one FMU; return (slave, {name: value reference})."""
    path = str(Path(fmu_dir) / f"{model}.fmu")
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=extract(path), modelIdentifier=model, instanceName=instance
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    for name, value in parameters.items():
        if isinstance(value, int):
            slave.setInteger([vr[name]], [value])
        else:
            slave.setReal([vr[name]], [value])
    return slave, vr


def run(fmu_dir, pedal):
    """Simulate one start; return (time, engine speed, output speed, sigma_cmd) arrays."""
    ped, pv = load(
        fmu_dir, "PedalSource", "pedal", {"profile": 0, "step_opening": pedal, "step_time": 0.0}
    )
    ctl, cv = load(fmu_dir, "FuzzyStartController", "controller", {})
    plant, qv = load(fmu_dir, "HmcvtPlant", "plant", {"initial_pedal": pedal})
    for s in (ped, ctl, plant):
        s.enterInitializationMode()
    for s in (ped, ctl, plant):
        s.exitInitializationMode()
    feedback = ["engine_speed", "engine_speed_target", "speed_ratio", "c1_slip_speed"]
    commands = ["sigma_cmd", "c0_pressure_cmd", "c1_pressure_cmd"]
    period_ns = control_period_ns(fmu_dir)
    rows = []
    for k in range(STOP_NS // H_NS):
        t_ns = k * H_NS
        ped.doStep(t_ns / 1e9, H_NS / 1e9)
        p = ped.getReal([pv["pedal"]])[0]
        if t_ns % period_ns == 0:  # controller: pedal now, plant outputs from t
            ctl.setReal(
                [cv["pedal"]] + [cv[n] for n in feedback],
                [p, *plant.getReal([qv[n] for n in feedback])],
            )
            ctl.doStep(t_ns / 1e9, period_ns / 1e9)
        sigma_cmd, *clutches = ctl.getReal([cv[n] for n in commands])
        plant.setReal([qv["pedal"]] + [qv[n] for n in commands], [p, sigma_cmd, *clutches])
        plant.doStep(t_ns / 1e9, H_NS / 1e9)
        w_e, w_o = plant.getReal([qv["engine_speed"], qv["output_speed"]])
        rows.append(((t_ns + H_NS) / 1e9, w_e, w_o, sigma_cmd))
    for s in (ped, ctl, plant):
        s.terminate()
        s.freeInstance()
    return np.array(rows).T


def main(argv):
    """Run one start and print (or write) the result."""
    fmu_dir = argv[1] if len(argv) > 1 else "fmus"
    pedal = float(argv[2]) if len(argv) > 2 else 0.5
    t, w_e, w_o, sigma_cmd = run(fmu_dir, pedal)
    if len(argv) > 3:
        header = "time,plant.engine_speed,plant.output_speed,controller.sigma_cmd"
        np.savetxt(
            argv[3],
            np.column_stack([t, w_e, w_o, sigma_cmd]),
            delimiter=",",
            header=header,
            comments="",
            fmt="%.17g",
        )
    full = t[np.argmax(sigma_cmd >= 1.0)] if sigma_cmd.max() >= 1.0 else float("nan")
    print(
        f"pedal {pedal:.2f}: sigma_cmd reaches 1 at {full:.2f} s; "
        f"minimum engine speed {w_e.min() * 30 / np.pi:.0f} r/min"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
