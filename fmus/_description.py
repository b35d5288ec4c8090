"""What both shells add to their library's modelDescription: units, display units, ranges.

pythonfmu 0.7's and pythonfmu3's variables carry no unit; each shell's ``to_xml`` inserts
:func:`unit_definitions` and gives every variable its :func:`typed_attributes` (FMI 2.0 and
3.0 share their form).
"""

from collections.abc import Iterable
from xml.etree.ElementTree import Element, SubElement

from hmcvt_ports import UNITS, Port

__all__ = ["float_units", "typed_attributes", "unit_definitions"]

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def unit_definitions(units: set[str]) -> Element:
    """Return the ``UnitDefinitions`` element (FMI 2.0 and 3.0 share its form).

    Parameters
    ----------
    units : set of str
        Unit names, keys of :data:`hmcvt_ports.UNITS`.
    """
    node = Element("UnitDefinitions")
    for name in sorted(units):
        exponents, displays = UNITS[name]
        unit = SubElement(node, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: str(exponents[k]) for k in _BASE_UNITS if k in exponents})
        for display, factor in displays:
            SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))
    return node


def float_units(variables: Iterable[Port]) -> set[str]:
    """Return the units of the real variables among `variables`."""
    return {p.unit for p in variables if p.kind is float}


def typed_attributes(port: Port) -> dict[str, str]:
    """Return the unit, display unit and range attributes of a variable."""
    attributes = {}
    if port.kind is float:
        attributes["unit"] = port.unit
        if port.display_unit:
            attributes["displayUnit"] = port.display_unit
    for bound in ("min", "max"):
        value = getattr(port, bound)
        if value is not None and port.kind in (int, float):
            attributes[bound] = repr(port.kind(value))
    return attributes
