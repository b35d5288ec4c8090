"""The built FMUs declare exactly the library declarations: ports, parameters, units, ranges."""

import dataclasses
import math
from typing import Any

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402

from fmus.models import MODELS, adapter_class  # noqa: E402
from fuzzy_ctrl import StartController, default_controller_params  # noqa: E402
from fuzzy_ctrl import params_to_flat as controller_flat  # noqa: E402
from hmcvt_plant import Plant, default_params, params_to_flat  # noqa: E402
from hmcvt_plant.driver import PedalProfile, default_pedal_params, pedal_params_to_flat  # noqa: E402
from hmcvt_plant.model import MODEL_PARAMETER  # noqa: E402
from hmcvt_ports import KINDS, Port  # noqa: E402

pytestmark = pytest.mark.integration

#: Each FMU's library: (port declaration, default parameters, their flat values, extras).
LIBRARIES = {
    "HmcvtPlant": (Plant.ports, default_params(), params_to_flat, (MODEL_PARAMETER,)),
    "FuzzyStartController": (
        StartController.ports,
        default_controller_params(),
        controller_flat,
        (),
    ),
    "PedalSource": (PedalProfile.ports, default_pedal_params(), pedal_params_to_flat, ()),
}


def _field_metadata(params: Any, prefix: str = "") -> dict[str, tuple[dict, str]]:
    """Return flat name -> (field metadata, description suffix) of a dataclass tree.

    A tuple field ``name`` gives ``name_1``, ``name_2``, ... described as "... 1", "... 2".
    """
    found = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if dataclasses.is_dataclass(value):
            found |= _field_metadata(value, f"{prefix}{f.name}_")
        elif isinstance(value, tuple):
            found |= {
                f"{prefix}{f.name}_{i}": (f.metadata, f" {i}") for i in range(1, len(value) + 1)
            }
        else:
            found[f"{prefix}{f.name}"] = (f.metadata, "")
    return found


def _expected(port: Port) -> dict[str, Any]:
    real = port.kind is float
    return {
        "name": port.name,
        "causality": port.causality,
        "type": KINDS[port.kind],
        "variability": port.variability,
        "unit": port.unit if real else None,
        "displayUnit": (port.display_unit or None) if real else None,
        "description": f"{port.description} [{port.unit}]",
        "start": None if port.start is None else float(port.start),
        "min": None if port.min is None else float(port.min),
        "max": None if port.max is None else float(port.max),
    }


def _declared(model: str) -> list[dict[str, Any]]:
    """The variables the library declares, in modelDescription order."""
    ports, params, flatten, extras = LIBRARIES[model]
    flat, meta = flatten(params), _field_metadata(params)
    assert set(flat) == set(meta)
    parameters = []
    for name, value in flat.items():
        m, suffix = meta[name]
        kind = int if isinstance(value, int) and not isinstance(value, bool) else float
        parameters.append(
            Port(
                name,
                "parameter",
                m["description"] + suffix,
                m["unit"],
                kind=kind,
                start=value,
                min=m.get("min"),
                max=m.get("max"),
            )
        )
    return [_expected(p) for p in (*ports, *parameters, *extras)]


def _built(fmu) -> list[dict[str, Any]]:
    md = read_model_description(str(fmu))

    def number(text):
        return None if text is None else float({"true": 1, "false": 0}.get(text, text))

    return [
        {
            "name": v.name,
            "causality": v.causality,
            "type": v.type,
            "variability": v.variability,
            "unit": v.unit,
            "displayUnit": v.displayUnit,
            "description": v.description,
            "start": number(v.start),
            "min": number(v.min),
            "max": number(v.max),
        }
        for v in md.modelVariables
    ]


@pytest.mark.parametrize("model", list(MODELS))
def test_built_model_description_is_the_library_declaration(built_fmus, model):
    assert adapter_class(model).ports is LIBRARIES[model][0]
    declared, built = _declared(model), _built(built_fmus[model])
    assert [v["name"] for v in built] == [v["name"] for v in declared]
    for want, got in zip(declared, built, strict=True):
        for key, value in want.items():
            if isinstance(value, float) and isinstance(got[key], float):
                assert math.isclose(got[key], value, rel_tol=0, abs_tol=0), (want["name"], key)
            else:
                assert got[key] == value, (want["name"], key, got[key], value)
