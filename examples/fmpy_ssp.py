"""Run an exported .ssp in FMPy's own SSP runner and print or save the connectors.

Usage: ``python examples/fmpy_ssp.py results/hmcvt_start.ssp [OUT.csv]``
(write the archive first with ``hmcvt export-ssp --out results/hmcvt_start.ssp``).
``fmpy.ssp.simulation.simulate_ssp`` reads the parameter values the SSD binds but does not
apply them; it applies one ``parameter_set`` whose names are ``instance.variable``, so
:func:`parameter_set` builds that from the archive's bindings. Its loop is Jacobi: every
component steps at the one step size (a component's stepSizeHint is ignored) from the
connector values of the previous step, and every connector starts at 0.0. Each row holds
the values after the step that starts at its ``time``; :func:`run_ssp` reports them at the
step's end, like our master and libcosim.
"""

import sys
from xml.etree import ElementTree as ET
from zipfile import ZipFile

import numpy as np
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import ParameterSet, read_ssd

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


def parameter_set(ssp_path):
    """Return the archive's inline parameter bindings as one FMPy ParameterSet."""
    parameters = []
    for component in read_ssd(ssp_path).system.elements:
        for binding in component.parameterBindings:
            for values in binding.parameterValues:
                for parameter in values.parameters:
                    parameter.name = f"{component.name}.{parameter.name}"
                    parameters.append(parameter)
    return ParameterSet(name="parameters", parameters=parameters)


def run_ssp(ssp_path):
    """Run the archive to its stop time; return a structured array, ``time`` first.

    One row per step, ``time`` the step's end; columns are the connectors as
    ``instance.variable``.
    """
    step_s, stop_s = experiment(ssp_path)
    # fmpy adds the step to a float time and runs while time < stop: stop a bit short of
    # the last step so that rounding cannot add one
    rows = simulate_ssp(
        str(ssp_path),
        stop_time=stop_s - 0.5 * step_s,
        step_size=step_s,
        parameter_set=parameter_set(ssp_path),
    )
    rows["time"] = step_s * np.arange(1, len(rows) + 1)
    return rows


def main(argv):
    """Run the archive given on the command line; print samples or write a CSV."""
    path = argv[1] if len(argv) > 1 else "results/hmcvt_start.ssp"
    result = run_ssp(path)
    if len(argv) > 2:  # CSV with full precision, header as FMPy writes it
        header = ",".join(f'"{n}"' for n in result.dtype.names)
        table = np.column_stack([result[n].astype(float) for n in result.dtype.names])
        np.savetxt(argv[2], table, delimiter=",", header=header, comments="", fmt="%.17g")
    names = ["time", "plant.engine_speed", "plant.output_speed", "controller.sigma_cmd"]
    for row in result[:: max(1, len(result) // 10)]:
        print("  ".join(f"{name}={row[name]:.6g}" for name in names))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
