"""Run an exported .ssp in ecos (PyPI ``ecospy``) and print or save recorded variables.

Usage: ``python examples/ecos_ssp.py results/hmcvt_start.ssp [OUT.csv]``
(write the archive first with ``hmcvt export-ssp --out results/hmcvt_start.ssp``; ecospy
needs Debian's ``libtbb12``). ecos applies the archive's parameter values only when
``init(parameter_set=...)`` names their ParameterSet: ours is ``"parameters"``
(``cosim.exchange.ssp.PARAMETER_SET``). Its fixed-step algorithm is Jacobi with every component at
the one step size given here (a component's osp:StepSizeHint is not used).
"""

import sys
from xml.etree import ElementTree as ET
from zipfile import ZipFile

import numpy as np
from ecospy import EcosSimulation

from cosim import PARAMETER_SET

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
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

    record: list of Real variables as "instance.variable". One row per step, after it.
    """
    step_s, stop_s = experiment(ssp_path)
    sim = EcosSimulation(ssp_path=str(ssp_path), step_size=step_s)
    try:
        sim.init(parameter_set=PARAMETER_SET)
        dtype = [("time", float)] + [(name, float) for name in record]
        rows = np.zeros(round(stop_s / step_s), dtype=dtype)
        names = [name.replace(".", "::", 1) for name in record]  # ecos: instance::variable
        for k in range(len(rows)):
            sim.step()
            rows[k] = (sim.get_time(), *(sim.get_real(name) for name in names))
        sim.terminate()
    finally:
        sim.free()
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
