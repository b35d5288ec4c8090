"""hmcvt_ports.params: the one parameter idiom (field, validator, flat names, coded choices)."""

import dataclasses
import math

import pytest

from hmcvt_ports import (
    Coded,
    Port,
    Validated,
    check,
    flat_fields,
    flatten,
    param,
    parameter_ports,
    unflatten,
)


class Shape(Coded):
    """A coded choice of the toy parameters."""

    FLAT = 0
    STEEP_RAMP = 1
    CURVE = 2


class ToyError(ValueError):
    """The toy library's parameter error."""


@dataclasses.dataclass(frozen=True)
class Inner(Validated):
    """A toy group: flat names ``inner_<field>``."""

    _group = "inner"
    _error = ToyError

    gain: float = param(2.0, "1", "a gain", 0.0, exclusive_min=True)
    count: int = param(3, "1", "a count", 1, 9, kind=int)
    shape: Shape = param(Shape.STEEP_RAMP, "1", "a shape")

    def _check(self) -> None:
        if self.gain > 100.0 * self.count:
            raise ToyError(f"inner_gain must be at most 100 inner_count, got {self.gain}")


@dataclasses.dataclass(frozen=True)
class Root(Validated):
    """A toy parameter tree: a scalar, a tuple and a group."""

    _error = ToyError

    time: float = param(1.0, "s", "a time", 0.0, 10.0)
    table: tuple[float, ...] = param((0.0, 0.5, 1.0), "1", "a table", 0.0, 1.0)
    inner: Inner = dataclasses.field(default_factory=Inner)


def test_param_metadata_names_only_what_is_declared():
    meta = {f.name: dict(f.metadata) for f in dataclasses.fields(Inner)}
    assert meta["gain"] == {
        "unit": "1",
        "description": "a gain",
        "kind": float,
        "min": 0.0,
        "exclusive_min": True,
    }
    assert meta["count"] == {"unit": "1", "description": "a count", "kind": int, "min": 1, "max": 9}
    assert meta["shape"] == {
        "unit": "1",
        "description": "a shape",
        "kind": int,
        "min": 0,
        "max": 2,
        "choices": Shape,
    }


@pytest.mark.parametrize(
    ("default", "kind"), [(1, float), (1.5, int), (True, int), ((0, 1), float)]
)
def test_param_refuses_a_default_of_another_kind(default, kind):
    with pytest.raises(TypeError, match="is not of kind"):
        param(default, "1", "d", kind=kind)


def test_validated_converts_each_value_to_its_kind():
    r = Root(time=2, table=(0, 1, 0.5), inner=Inner(gain=3, count=4.0, shape=" Curve "))
    assert (type(r.time), r.time) == (float, 2.0)
    assert [type(v) for v in r.table] == [float] * 3
    assert (type(r.inner.count), r.inner.count) == (int, 4)
    assert r.inner.shape is Shape.CURVE
    assert Inner(shape=2.0).shape is Shape.CURVE


@pytest.mark.parametrize(
    ("make", "value", "declared"),
    [
        (lambda v: Inner(gain=v), 0.0, Port("inner_gain", "parameter", "g", start=1.0, min=0.0,
                                            exclusive_min=True)),
        (lambda v: Inner(gain=v), math.nan, Port("inner_gain", "parameter", "g", start=1.0,
                                                 min=0.0, exclusive_min=True)),
        (lambda v: Inner(count=v), 10, Port("inner_count", "parameter", "c", kind=int, start=1,
                                            min=1, max=9)),
        (lambda v: Inner(count=v), 2.5, Port("inner_count", "parameter", "c", kind=int, start=1,
                                             min=1, max=9)),
        (lambda v: Root(time=v), -1.0, Port("time", "parameter", "t", "s", start=1.0, min=0.0,
                                            max=10.0)),
        (lambda v: Root(table=(0.0, v, 1.0)), 1.5, Port("table_2", "parameter", "t", start=0.0,
                                                        min=0.0, max=1.0)),
    ],
)  # fmt: skip
def test_a_refused_number_gets_the_ports_message(make, value, declared):
    """The same check as a port's (hmcvt_ports.Port.problem), under the flat name."""
    expected = declared.problem(value)
    assert expected and str(value) in expected
    with pytest.raises(ToyError) as info:
        make(value)
    assert str(info.value) == expected


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Inner(gain="big"), r"inner_gain must be a real number \[1\], got 'big'"),
        (lambda: Inner(count=True), r"inner_count must be a real number \[1\], got True"),
        (lambda: Inner(shape=3), "inner_shape must be one of 0 = flat, 1 = steep_ramp, 2 = curve"),
        (lambda: Inner(shape="round"), r"inner_shape must be one of .*; got 'round'"),
        (lambda: Root(table=[0.0, 0.5, 1.0]), "table must be a tuple of 3 numbers"),
        (lambda: Root(table=(0.0, 1.0)), "table must have 3 entries, got 2"),
        (lambda: Root(inner=Root()), "Root.inner must be an instance of Inner, got Root"),
        (lambda: Inner(gain=500.0, count=2), "inner_gain must be at most 100 inner_count"),
    ],
)
def test_a_refused_value_names_the_parameter_and_what_is_allowed(make, match):
    with pytest.raises(ToyError, match=match):
        make()


def test_a_field_that_is_neither_param_nor_group_is_a_declaration_error():
    @dataclasses.dataclass(frozen=True)
    class Loose(Validated):
        x: float = 1.0

    with pytest.raises(TypeError, match="field x is neither a param"):
        Loose()


def test_flat_names_follow_the_tree_in_declaration_order():
    flat = flatten(Root())
    assert list(flat) == [
        "time", "table_1", "table_2", "table_3", "inner_gain", "inner_count", "inner_shape",
    ]  # fmt: skip
    assert (type(flat["inner_shape"]), flat["inner_shape"]) == (int, 1)
    assert [(n, i) for n, _, _, i in flat_fields(Root())][1:4] == [
        ("table_1", 1), ("table_2", 2), ("table_3", 3),
    ]  # fmt: skip


def test_unflatten_round_trips_and_keeps_defaults_for_missing_names():
    r = Root(time=3.0, table=(0.1, 0.2, 0.3), inner=Inner(count=5, shape=Shape.FLAT))
    assert unflatten(Root, flatten(r), "toy") == r
    partial = unflatten(Root, {"table_2": 0.9, "inner_shape": "curve"}, "toy")
    assert partial.table == (0.0, 0.9, 1.0) and partial.inner.shape is Shape.CURVE
    assert partial.time == Root().time


def test_unflatten_names_unknown_and_missing_names():
    with pytest.raises(ToyError, match=r"toy parameters: unknown \['tyme'\]; known are \['inner_"):
        unflatten(Root, {"tyme": 1.0}, "toy")
    flat = flatten(Root())
    del flat["time"]
    with pytest.raises(ToyError, match=r"^toy parameters: missing \['time'\]$"):
        unflatten(Root, flat, "toy", complete=True)
    flat["tyme"] = 1.0
    with pytest.raises(ToyError, match=r"missing \['time'\], unknown \['tyme'\]; known"):
        unflatten(Root, flat, "toy", complete=True)


def test_parameter_ports_carry_the_declaration_and_the_values():
    ports = parameter_ports(Root(table=(0.0, 0.25, 1.0)))
    assert list(ports) == list(flatten(Root()))
    table = ports["table_2"]
    assert (table.description, table.start, table.min, table.max) == ("a table 2", 0.25, 0.0, 1.0)
    gain = ports["inner_gain"]
    assert (gain.kind, gain.exclusive_min, gain.range_text()) == (float, True, "(0, inf)")
    shape = ports["inner_shape"]
    assert (shape.kind, type(shape.start), shape.start, shape.max) == (int, int, 1, 2)
    assert {p.causality for p in ports.values()} == {"parameter"}


def test_coded_names_and_parse():
    assert Shape.names() == ("flat", "steep_ramp", "curve")
    assert Shape.parse("STEEP_ramp", "s") is Shape.STEEP_RAMP
    assert Shape.parse(2, "s") is Shape.CURVE
    with pytest.raises(KeyError, match="s must be one of 0 = flat"):
        Shape.parse(1.5, "s", KeyError)


def test_check_returns_the_kind_or_raises_the_given_error():
    assert check("t_s", 2, "s") == 2.0 and type(check("t_s", 2, "s")) is float
    assert check("n", 3.0, kind=int) == 3 and type(check("n", 3.0, kind=int)) is int
    with pytest.raises(ToyError, match=r"^h_s must be within \[0, inf\) \[s\], got -0\.1$"):
        check("h_s", -0.1, "s", 0.0, error=ToyError)
