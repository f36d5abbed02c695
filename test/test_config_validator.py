"""The generic validator on its own: what a declaration gives, for any YAML (scenarios included)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pytest

from mav_replan_ros.core.config.schema import entry_key, key, schema, section, validate_mapping
from mav_replan_ros.core.errors import InputError


@schema
class Fault:
    t_fail: float = key("t_fail_s", "s", ge=0)
    eta: float = key("eta", gt=0, le=1)


@schema
class Run:
    name: str = key("name")
    rate: float = key("rate_hz", gt=0)
    fault: Fault | None = key("fault", default=None)
    mode: str = key("mode", default="fast", choices=("fast", "slow"))
    seed: int = key("seed", default=0, ge=0)
    top: float = key("top_km", "km", default=100e3, plus="body.radius")
    where: np.ndarray = key("where_km", "km", length=2, default=None, compare=False)


@schema
class Body:
    radius: float = key("radius_km", "km", gt=0)


@schema
class Entry:
    number: int = entry_key()
    tag: str = key("tag")


def test_defaults_optional_sections_and_units():
    r = validate_mapping(Run, {"name": "a", "rate_hz": 10}, "run.yaml")
    assert (r.name, r.rate, r.fault, r.mode, r.seed, r.top) == ("a", 10.0, None, "fast", 0, 100e3)
    assert type(r.rate) is float
    r = validate_mapping(
        Run,
        {"name": "a", "rate_hz": 10, "fault": {"t_fail_s": 3, "eta": 0.5}, "top_km": 2, "where_km": [1, 2]},
        "run.yaml",
        context={"body": Body(radius=5e3)},
    )
    assert r.fault == Fault(3.0, 0.5) and r.top == 7e3
    np.testing.assert_array_equal(r.where, [1e3, 2e3])
    assert validate_mapping(Run, {"name": "a", "rate_hz": 1, "fault": None}, "run.yaml").fault is None


@pytest.mark.parametrize(
    "mapping, message",
    [
        ({"name": "a", "rate_hz": 1, "sed": 3}, "run.yaml: unknown key 'sed'"),
        ({"name": "a", "rate_hz": 1, "fault": {"t_fail_s": 1, "eta": 0.5, "x": 1}}, "run.yaml: unknown key 'fault.x'"),
        ({"name": "a"}, "run.yaml: missing key 'rate_hz'"),
        ({"name": "a", "rate_hz": 1, "fault": {"t_fail_s": 1}}, "run.yaml: missing key 'fault.eta'"),
        ({"name": "a", "rate_hz": 1, "fault": 5}, "run.yaml: 'fault' must be a mapping"),
        ({"name": 5, "rate_hz": 1}, "run.yaml: 'name' must be a string, got 5"),
        ({"name": "a", "rate_hz": "abc"}, "run.yaml: 'rate_hz' must be a number, got 'abc'"),
        ({"name": "a", "rate_hz": True}, "run.yaml: 'rate_hz' must be a number, got True"),
        ({"name": "a", "rate_hz": float("inf")}, "run.yaml: 'rate_hz' must be a finite number"),
        ({"name": "a", "rate_hz": 0}, "run.yaml: 'rate_hz' must be > 0, got 0.0"),
        ({"name": "a", "rate_hz": 1, "seed": "abc"}, "run.yaml: 'seed' must be an integer, got 'abc'"),
        ({"name": "a", "rate_hz": 1, "mode": "warp"}, "run.yaml: 'mode' must be one of fast, slow, got 'warp'"),
        ({"name": "a", "rate_hz": 1, "where_km": [1, 2, 3]}, "run.yaml: 'where_km' must be a list of 2 numbers"),
        ({"name": "a", "rate_hz": 1, "where_km": [1, False]}, "run.yaml: 'where_km' must be a number, got False"),
        ([1, 2], "run.yaml must hold a mapping"),
    ],
)
def test_every_failure_is_one_line(mapping, message):
    with pytest.raises(InputError) as exc:
        validate_mapping(Run, mapping, "run.yaml")
    assert str(exc.value) == message or str(exc.value).startswith(message)
    assert len(str(exc.value).splitlines()) == 1


def test_records_under_integer_keys():
    got = validate_mapping(Mapping[int, Entry], {2: {"tag": "b"}, 1: {"tag": "a"}}, "e.yaml")
    assert got == {2: Entry(2, "b"), 1: Entry(1, "a")}
    with pytest.raises(InputError, match="e.yaml: key 'x' must be an integer"):
        validate_mapping(Mapping[int, Entry], {"x": {"tag": "a"}}, "e.yaml")
    with pytest.raises(InputError, match="e.yaml: missing key '3.tag'"):
        validate_mapping(Mapping[int, Entry], {3: {}}, "e.yaml")


def test_a_declaration_must_be_complete():
    @dataclasses.dataclass(frozen=True)
    class Loose:
        a: float = key("a")
        b: float = 0.0

    with pytest.raises(TypeError, match="Loose.b is not declared"):
        validate_mapping(Loose, {"a": 1}, "x.yaml")
    with pytest.raises(ValueError, match="unknown unit"):
        key("a_furlong", "furlong")


def test_sections_are_nested_schemas():
    @schema
    class Outer:
        body: Body = section("body")

    assert validate_mapping(Outer, {"body": {"radius_km": 2}}, "o.yaml") == Outer(Body(2e3))
    with pytest.raises(InputError, match="o.yaml: 'body.radius_km' must be > 0 km, got -2.0"):
        validate_mapping(Outer, {"body": {"radius_km": -2}}, "o.yaml")
