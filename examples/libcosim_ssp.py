"""Run an exported .ssp in libcosim (libcosimpy) and print the recorded variables.

Usage: ``python examples/libcosim_ssp.py results/hmcvt_start.ssp [OUT.csv]``
(write the archive first with ``hmcvt export-ssp --out results/hmcvt_start.ssp``).
libcosim reads the base step from the OSP FixedStepAlgorithm annotation and each
component's own step from its osp:StepSizeHint; its fixed-step algorithm is Jacobi-like.
"""

import sys
from xml.etree import ElementTree as ET
from zipfile import ZipFile

import numpy as np
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}


def experiment(ssp_path):
    """Return (base step [s], stop time [s]) from the archive's SystemStructure.ssd."""
    with ZipFile(ssp_path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    default = root.find("ssd:DefaultExperiment", NS)
    algo = default.find(".//osp:FixedStepAlgorithm", NS)
    return float(algo.get("baseStepSize")), float(default.get("stopTime"))


def run_ssp(ssp_path, record):
    """Run the archive to its stop time; return a structured array, ``time`` first.

    record: list of "instance.variable" names (Real, Integer or Boolean).
    One row per base step, after each step (libcosim initializes on the first step).
    """
    step_s, stop_s = experiment(ssp_path)
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp_path))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    readers = {
        CosimVariableType.REAL: observer.last_real_values,
        CosimVariableType.INTEGER: observer.last_integer_values,
        CosimVariableType.BOOLEAN: observer.last_boolean_values,
    }
    columns = []  # (name, slave index, value reference, type)
    for item in record:
        instance, variable = item.split(".", 1)
        for v in execution.slave_variables(index[instance]):
            if v.name.decode() == variable:
                columns.append((item, index[instance], v.reference, CosimVariableType(v.type)))
    kinds = {CosimVariableType.INTEGER: np.int32, CosimVariableType.BOOLEAN: np.bool_}
    dtype = [("time", float)] + [(c[0], kinds.get(c[3], float)) for c in columns]
    n_steps = round(stop_s / step_s)
    rows = np.zeros(n_steps, dtype=dtype)
    for k in range(n_steps):
        if not execution.step():
            raise RuntimeError(f"libcosim step {k + 1} failed: {execution.status()}")
        rows["time"][k] = execution.status().current_time / 1e9  # integer nanoseconds
        for name, slave, ref, typ in columns:
            rows[name][k] = readers[typ](slave, [ref])[0]
    return rows


def main(argv):
    """Run the archive given on the command line; print samples or write a CSV."""
    path = argv[1] if len(argv) > 1 else "results/hmcvt_start.ssp"
    names = [
        "plant.engine_speed",
        "plant.output_speed",
        "plant.speed_ratio",
        "plant.pressure_difference",
        "controller.sigma_cmd",
    ]
    result = run_ssp(path, names)
    if len(argv) > 2:  # CSV with full precision, header as FMPy writes it
        header = ",".join(f'"{n}"' for n in result.dtype.names)
        table = np.column_stack([result[n] for n in result.dtype.names])
        np.savetxt(argv[2], table, delimiter=",", header=header, comments="", fmt="%.17g")
    for row in result[:: max(1, len(result) // 10)]:
        print("  ".join(f"{name}={row[name]:.6g}" for name in result.dtype.names))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
