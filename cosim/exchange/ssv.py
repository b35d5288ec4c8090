"""SSP parameter values (SSV 1.0): a value's literal, a standalone parameter set file."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from xml.etree import ElementTree as ET

from hmcvt_ports.files import replace_atomically

__all__ = ["SSV_NAMESPACE", "literal", "write_ssv"]

SSV_NAMESPACE = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def literal(typ: str, value: object) -> str:
    """Return the SSV text of ``value`` as a ``Real``, ``Integer``, ``Boolean`` or other."""
    if typ == "Real":
        return repr(float(value))
    if typ == "Integer":
        return str(int(value))
    if typ == "Boolean":
        return "true" if value else "false"
    return str(value)


def write_ssv(path: str | os.PathLike, values: Mapping[str, float | int | bool], name: str) -> Path:
    """Write a standalone parameter set (``.ssv``) of ``instance.variable`` values.

    Real, Integer or Boolean by the Python type of each value; FMPy's SSP runner applies
    such a set by its name (``parameter_set``, docs/cosim.md).
    """
    ET.register_namespace("ssv", SSV_NAMESPACE)
    root = ET.Element(f"{{{SSV_NAMESPACE}}}ParameterSet", version="1.0", name=name)
    params = ET.SubElement(root, f"{{{SSV_NAMESPACE}}}Parameters")
    for key, value in values.items():
        typ = (
            "Boolean"
            if isinstance(value, bool)
            else "Integer"
            if isinstance(value, int)
            else "Real"
        )
        par = ET.SubElement(params, f"{{{SSV_NAMESPACE}}}Parameter", name=key)
        ET.SubElement(par, f"{{{SSV_NAMESPACE}}}{typ}", value=literal(typ, value))
    text = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    out = Path(path)
    replace_atomically(out, lambda tmp: tmp.write_bytes(text))
    return out
