"""hmcvt_ports: the port record, its checks, the collection; ports are spelled only once."""

import ast
import math
from pathlib import Path

import pytest

from fuzzy_ctrl import StartController
from hmcvt_plant import Plant
from hmcvt_plant.driver import PedalProfile
from hmcvt_ports import UNITS, Port, Ports

ROOT = Path(__file__).resolve().parents[2]


def test_port_defaults_follow_causality_and_unit():
    speed = Port("n", "output", "speed", "rad/s")
    assert (speed.variability, speed.display_unit) == ("continuous", "rpm")
    assert speed.display_factor == pytest.approx(30.0 / math.pi)
    flag = Port("f", "output", "flag", kind=bool)
    assert (flag.variability, flag.display_unit, flag.display_factor) == ("discrete", "", 1.0)
    par = Port("p", "parameter", "pressure", "Pa", start=1e6, display_unit="bar")
    assert (par.variability, par.display_factor) == ("fixed", 1e-5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "a b"}, "Python identifier"),
        ({"causality": "local"}, "causality must be one of"),
        ({"unit": "furlong"}, "unit 'furlong' is not one of"),
        ({"kind": str}, "kind must be one of"),
        ({"display_unit": "km/h"}, r"display unit 'km/h' is not one of \['rpm'\]"),
        ({"start": None}, "needs a start value"),
        ({"start": 2.0}, r"start value refused: x must be within \[0, 1\]"),
        ({"variability": "tunable"}, "variability must be one of"),
    ],
)
def test_port_refuses_inconsistent_declarations(kwargs, match):
    base = {"name": "x", "causality": "input", "description": "d", "unit": "rad/s"}
    base |= {"start": 0.5, "min": 0.0, "max": 1.0} | kwargs
    with pytest.raises(ValueError, match=match):
        Port(**base)


def test_output_takes_no_start_or_reference_and_parameters_no_reference():
    with pytest.raises(ValueError, match="an output takes neither"):
        Port("y", "output", "d", start=0.0)
    with pytest.raises(ValueError, match="only an input takes a reference"):
        Port("p", "parameter", "d", start=0.0, reference=((0.0, 1.0),))


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        (0.5, None),
        (1, None),
        (1.5, "x must be within [0, 1] [1], got 1.5"),
        (math.nan, "x must be a finite number within [0, 1] [1], got nan"),
        (math.inf, "x must be a finite number within [0, 1] [1], got inf"),
        ("0.5", "x must be of type float, got '0.5'"),
    ],
)
def test_port_problem_names_value_and_range(value, problem):
    assert Port("x", "input", "d", start=0.0, min=0.0, max=1.0).problem(value) == problem


def test_exclusive_minimum_is_an_open_interval():
    port = Port("k", "parameter", "d", "s", start=1.0, min=0.0, exclusive_min=True)
    assert port.range_text() == "(0, inf)"
    assert port.problem(0.0) == "k must be within (0, inf) [s], got 0.0"
    assert port.problem(1e-300) is None


def test_ports_by_name_by_attribute_and_by_causality():
    a = Port("a", "input", "d", start=0.0)
    b = Port("b", "output", "d")
    ports = Ports(a, b)
    assert (ports.a, ports["b"], list(ports), len(ports)) == (a, b, [a, b], 2)
    assert (ports.inputs, ports.outputs, ports.input_names) == ((a,), (b,), ("a",))
    assert "a" in ports and "c" not in ports
    with pytest.raises(AttributeError, match=r"no port 'c'; the ports are \['a', 'b'\]"):
        _ = ports.c
    with pytest.raises(ValueError, match=r"unique, got \['a'\]"):
        Ports(a, a)


def test_read_inputs_checks_each_input_with_the_callers_error():
    ports = Ports(Port("u", "input", "d", start=0.0, min=0.0), Port("y", "output", "d"))
    assert ports.read_inputs({"u": 2, "other": 1.0}, "sim", KeyError) == (2.0,)
    with pytest.raises(LookupError, match=r"sim input 'u' missing; the inputs are \['u'\]"):
        ports.read_inputs({}, "sim", LookupError)
    with pytest.raises(ArithmeticError, match=r"sim input u must be within \[0, inf\)"):
        ports.read_inputs({"u": -1.0}, "sim", ArithmeticError)


def test_every_unit_has_si_exponents_and_positive_display_factors():
    for name, (exponents, displays) in UNITS.items():
        assert set(exponents) <= {"kg", "m", "s", "A", "K", "mol", "cd", "rad"}, name
        assert all(factor > 0 for _, factor in displays), name


def _string_constants(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and type(n.value) is str}


#: Files of fmus/ and cosim/ that may spell a port name, and why.
SPELLED = {
    "cosim/engine/system.py": "the study's wiring",
    "cosim/study/metrics.py": "the columns the study measures",
}


def _metric_keys() -> set[str]:
    """The keys of the start metrics in display units: words of the metrics module, not ports."""
    import dataclasses

    from cosim.study.metrics import StartMetrics

    nan = float("nan")
    required = (
        f
        for f in dataclasses.fields(StartMetrics)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    fields = {f.name: nan for f in required}
    return set(StartMetrics(**fields).display())


#: The same words used for something else than a port.
HOMONYMS = {
    (
        "cosim/batch/scenarios.py",
        "pedal",
    ): "the pedal opening's name among a batch study's dimensions",
    ("cosim/batch/sensitivity.py", "sigma"): "the standard deviation of Morris' elementary effects",
    ("cosim/study/tables.py", "intention"): "a key of the --json rows (schema 3), not the port",
}


def test_no_adapter_or_host_module_spells_a_port_name():
    names = {p.name for cls in (Plant, StartController, PedalProfile) for p in cls.ports}
    names -= _metric_keys()  # "pedal", "start_complete": metrics' keys too (their own module)
    found = []
    for package in ("fmus", "cosim"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel in SPELLED:
                continue
            words = sorted(_string_constants(path) & names)
            found += [f"{rel}: {word!r}" for word in words if (rel, word) not in HOMONYMS]
    assert not found, "read these names from the library declarations (Ports): " + str(found)
