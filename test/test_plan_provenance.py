"""Only this run's replanner's plans are flown, and only plans this vehicle can fly now:
the HMAC tag, and the vehicle's own checks on a plan."""

import dataclasses

import numpy as np
import pytest

from mav_replan_ros.core.flight.plan_acceptance import refusal
from mav_replan_ros.ros import conversions as cv
from mav_replan_ros.ros.provenance import authentic, new_key, sign


@pytest.fixture(scope="module")
def plan2(case_plans):
    return case_plans[2]


def _initial(plan):
    f = plan.fault
    return (f.t, f.r, f.v, f.m)


def test_the_replanners_own_plan_is_admissible(cfg, plan2):
    assert refusal(cfg, plan2.phases, _initial(plan2), _initial(plan2)) is None
    t, r, v, m = _initial(plan2)  # the vehicle 2 s before the plan's start: the look-ahead
    assert refusal(cfg, plan2.phases, _initial(plan2), (t - 2.0, r - 2.0 * v, v, m + 6.0)) is None


def _with(plan, name, **changes):
    return [dataclasses.replace(p, **changes) if p.name == name else p for p in plan.phases]


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda p: _with(p, "ascent", u=p.phases[0].u * 1e308), "not unit vectors"),
        (lambda p: _with(p, "orbit", u=p.phases[2].u * 0.5), "not unit vectors"),
        (
            lambda p: _with(p, "ascent", thrust=5.0 * p.phases[0].thrust, mdot=5.0 * p.phases[0].mdot),
            "is not the stage's",
        ),
        (lambda p: _with(p, "orbit", mdot=0.5 * p.phases[2].mdot), "specific impulse"),
        (lambda p: _with(p, "orbit", tf=p.phases[2].t0 + 5000.0), "exceeds the stage's propellant"),
        (lambda p: _with(p, "coast", thrust=100.0), "the coast has thrust"),
        (lambda p: [p.phases[2], p.phases[0], p.phases[1]], "remaining flight phases"),
        (lambda p: _with(p, "coast", tf=p.phases[1].tf + 3.0), "not contiguous"),
    ],
)
def test_a_plan_this_vehicle_cannot_fly_is_refused(cfg, plan2, mutate, reason):
    why = refusal(cfg, mutate(plan2), _initial(plan2), _initial(plan2))
    assert why is not None and reason in why, why


@pytest.mark.parametrize(
    "shift, reason",
    [
        ((500.0, np.array([50e3, 0, 0]), 0.0, 0.0), "starts"),
        ((0.0, np.array([50e3, 0, 0]), 0.0, 0.0), "km from the vehicle"),
        ((0.0, 0.0, np.array([0, 400.0, 0]), 0.0), "m/s off"),
        ((0.0, 0.0, 0.0, 40.0), "kg"),
    ],
)
def test_a_plan_from_elsewhere_is_refused(cfg, plan2, shift, reason):
    t, r, v, m = _initial(plan2)
    dt, dr, dv, dm = shift
    why = refusal(cfg, plan2.phases, _initial(plan2), (t + dt, r + dr, v + dv, m + dm))
    assert why is not None and reason in why, why


def test_the_tag_covers_every_field_and_needs_the_key(plan2):
    key = new_key().encode()
    msg = sign(cv.plan_msg(plan2, 1, plan2.fault.t), key, "/mav_replanner")
    assert authentic(msg, key) and msg.publisher == "/mav_replanner"
    assert not authentic(msg, new_key().encode()) and not authentic(msg, b"")
    msg.phases[0].u[7] += 1e-12
    assert not authentic(msg, key)  # any change, however small
    unsigned = cv.plan_msg(plan2, 1, plan2.fault.t)
    assert not authentic(unsigned, key)


def test_a_fault_events_tag_covers_every_field_and_is_not_a_plans(plan2):
    """The detector's fault events are signed like plans: any change breaks the tag,
    another key does not make it, and a tag made for another message does not verify it."""
    from mav_replan_msgs.msg import FaultEvent

    key = new_key().encode()
    m = FaultEvent(
        detection_time_s=37.0,
        estimated_fault_time_s=36.78,
        estimated_eta=0.2412,
        confidence=1.0,
        samples=5,
        stage=1,
        sequence=1,
    )
    sign(m, key, "/mav_fault_detector")
    assert authentic(m, key) and m.publisher == "/mav_fault_detector" and len(m.auth) == 64
    assert not authentic(m, new_key().encode()) and not authentic(m, b"")
    for name, value in [
        ("estimated_eta", 1e-9),
        ("detection_time_s", 37.1),
        ("stage", 2),
        ("sequence", 2),
        ("publisher", "/outsider"),
    ]:
        changed = FaultEvent(**{f: getattr(m, f) for f in m.get_fields_and_field_types()})
        assert authentic(changed, key)
        setattr(changed, name, value)
        assert not authentic(changed, key), name
    plan = sign(cv.plan_msg(plan2, 1, plan2.fault.t), key, "/mav_fault_detector")
    m.auth = plan.auth  # a valid tag, of another message (and type)
    assert not authentic(m, key)
    assert sign(FaultEvent(), b"", "/mav_fault_detector").auth == ""  # no key: unsigned
