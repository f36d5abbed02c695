"""The lockstep clock's rules without ROS (runtime/lockstep.py): the replanner's pace holds the
simulator while a solve runs, sends it to a held answer's time or to the cycle's next due time,
and waits for a declaration the detector sent; the simulator flies only what the pace allows, in
chunks, to the first sample at or after the hold."""

import math

import pytest

from mav_replan_ros.runtime.flight_clock import FlightClock
from mav_replan_ros.runtime.lockstep import EPS_S, Pace, chunk_end, flight_limit, replanner_pace, samples_to_fly


def pace(
    nav_t=40.0, det=40.0, pending=False, solving=False, answer=None, due=60.0, holding=False, plan_id=3, last=None
):
    return replanner_pace(nav_t, det, pending, solving, answer, due, holding, plan_id, last)


def test_the_pace_is_through_the_older_of_the_state_and_the_detector_and_holds_at_the_next_due_time():
    p = pace(nav_t=40.0, det=39.5)
    assert p == Pace(39.5, 60.0, 3)


@pytest.mark.parametrize(
    "kw, hold",
    [({"solving": True}, 40.0), ({"answer": 52.5}, 52.5), ({"holding": True}, math.inf), ({"due": 30.0}, 40.0 + EPS_S)],
)
def test_the_hold_while_solving_for_a_held_answer_in_the_final_hold_and_when_due(kw, hold):
    """Solving: the vehicle's time stands still; a held answer: fly to its time; the final hold: no
    hold; a due time already passed (the cycle did not ask from this state): one sample on."""
    assert pace(**kw).hold_s == pytest.approx(hold, abs=1e-12)


def test_a_declaration_not_yet_in_the_cycle_keeps_the_pace_where_it_was():
    last = pace(nav_t=38.0, det=38.0)
    p = pace(nav_t=38.5, det=38.5, pending=True, last=last)
    assert p.through_s == 38.0


def test_the_simulator_waits_for_every_sample_taken_and_for_the_newest_plan():
    p = Pace(40.0, 60.0, 3)
    assert flight_limit(40.0, None, 3) == 40.0  # no word yet
    assert flight_limit(40.5, p, 3) == 40.5  # the samples up to 40.5 are not all taken
    assert flight_limit(40.0, p, 2) == 40.0  # plan 3 is not in yet
    assert flight_limit(40.0, p, 3) == 60.0


@pytest.mark.parametrize(
    "t, limit, n",
    [(40.0, 40.0, 0), (40.0, 39.0, 0), (40.0, 60.0, 5), (40.0, 40.23, 3), (40.0, 40.0 + EPS_S, 1), (40.0, math.inf, 5)],
)
def test_samples_to_fly_are_a_chunk_at_most_and_reach_the_first_sample_at_or_after_the_limit(t, limit, n):
    assert samples_to_fly(t, limit, chunk_end("ascent", t, None, 0.5, 10.0), 0.1) == n


@pytest.mark.parametrize("hold", [20.1, 20.2, 20.3])
def test_chunks_end_on_the_grid_wherever_a_hold_ended_one(hold):
    """A hold set by a measured compute time ends a chunk a sample or two later on a loaded machine;
    the chunks after it end where they would have (every 0.5 s since launch), so a declaration's
    replan starts from the same state."""
    t = 20.0 + samples_to_fly(20.0, hold, chunk_end("ascent", 20.0, None, 0.5, 10.0), 0.1) * 0.1
    assert t == pytest.approx(hold)
    ends = []
    while t < 37.2:
        t += samples_to_fly(t, math.inf, chunk_end("ascent", t, None, 0.5, 10.0), 0.1) * 0.1
        ends.append(t)
    assert ends == pytest.approx([20.5 + 0.5 * k for k in range(len(ends))]) and ends[-1] == pytest.approx(37.5)


def test_a_flight_clock_without_extrapolation_is_the_newest_stamp():
    wall = iter([0.0, 5.0, 5.0])
    clock = FlightClock(wall=lambda: next(wall), extrapolate=False)
    clock.take(12.5)
    assert clock.age() == 0.0 and clock.now() == 12.5


@pytest.mark.parametrize(
    "phase, t, coast_end, end",
    [
        ("ascent", 30.0, None, 30.5),  # the burns: to the next multiple of the step
        ("ascent", 30.2, None, 30.5),
        ("orbit", 500.0, 470.0, 500.5),
        ("coast", 200.0, 470.0, 210.0),  # the coast: the longer chunk
        ("coast", 203.4, 470.0, 210.0),
        ("coast", 466.0, 470.0, 470.0),  # to the coast's planned end at most
        ("coast", 470.0, 470.0, 470.0 + EPS_S),  # at the end: one sample
        ("coast", 200.0, None, 200.5),  # no plan to say where the coast ends
    ],
)
def test_a_chunk_is_longer_in_the_coast_and_ends_at_the_coasts_planned_end(phase, t, coast_end, end):
    assert chunk_end(phase, t, coast_end, 0.5, 10.0) == pytest.approx(end, abs=1e-12)


def test_the_coasts_last_chunk_ends_on_the_sample_of_its_planned_end():
    assert samples_to_fly(466.0, math.inf, chunk_end("coast", 466.0, 470.0, 0.5, 10.0), 0.1) == 40


@pytest.mark.parametrize("dt", [0.1, 0.01, 0.001])
def test_chunks_stay_on_the_grid_on_a_clock_that_sums_its_steps(dt):
    """The simulator's clock adds dt per sample (1e-9 s off after 300 s at 1 000 Hz): every chunk
    still ends on the 0.5 s grid, none a sample past it."""
    t, ends = 0.0, []
    while len(ends) < 600:
        for _ in range(samples_to_fly(t, math.inf, chunk_end("orbit", t, None, 0.5, 10.0), dt)):
            t += dt
        ends.append(t)
    assert ends[-1] == pytest.approx(300.0) and max(abs(e - 0.5 * round(e / 0.5)) for e in ends) < 1e-7
