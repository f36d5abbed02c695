"""The lockstep clock of a graph (``mav-replan launch --lockstep``), without ROS: the simulator
flies as fast as the CPU allows, but never past what the guidance has not taken in or answered.

Gazebo and PX4 call this lockstep. Three nodes take part, each through a signed message of its
own (``mav_replan_msgs/Lockstep``):

- the detector says up to which sample it has processed (``through_s``) and its newest
  declaration's sequence;
- the replanner says (:func:`replanner_pace`) up to which sample both it and the detector have
  taken everything (its newest navigation state and IMU sample, the detector's ``through_s``, and every
  declaration the detector sent), and how far the simulator may fly (``hold_s``): no further than
  its state while a solve runs (the vehicle's time stands still while the computer works), to the
  answer's time with a compute scale K (the request's state time plus K x the measured compute
  time), else to the cycle's next due time, at least one sample;
- the simulator (:func:`flight_limit`, :func:`samples_to_fly`) flies, in chunks that end on a
  grid of ``step_s`` (longer in the coast: :func:`chunk_end`), up to the first sample at or after the
  hold, once the replanner has taken every sample flown so far and the simulator holds the plan
  the replanner last published; it says where each chunk ends, and a replan starts only from that
  chunk's last sample (so from the same state whatever order the messages come in).

So detection and state intake keep their rates in sim time, a replan takes effect K x its compute
time after its state whatever the machine's load, and the flight is bound by the CPU, not by the
wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EPS_S = 1e-6  # sim seconds: "the next sample after this one"
# sim seconds: a time this close to a grid point or a chunk's end is on it: a flight's clock sums
# its steps (1e-9 s off after 300 s at 1 000 Hz, the highest rate), and it is under EPS_S
TIME_TOL_S = 1e-7


@dataclass(frozen=True)
class Pace:
    """The replanner's word to the simulator."""

    through_s: float  # every sample up to here is taken [s]
    hold_s: float  # fly no further than the first sample at or after this [s] (inf: no hold)
    plan_id: int  # the newest plan published


def replanner_pace(
    nav_t: float,
    detector_through_s: float,
    declaration_pending: bool,
    solving: bool,
    answer_due_s: float | None,
    next_due_s: float,
    holding: bool,
    plan_id: int,
    last: Pace | None,
) -> Pace:
    """The replanner's pace after its tick.

    nav_t: its newest navigation state's stamp (that of the newest IMU sample in its vehicle
    estimate, if older); detector_through_s: the detector's; declaration_pending: a declaration the
    detector sent has not yet reached the cycle (the pace then stays where it was); solving: a solve
    is in progress; answer_due_s: the sim time a held answer takes effect (compute scale), else
    None; next_due_s: the cycle's next due time; holding: the cycle's final hold (it asks for
    nothing more)."""
    through = min(nav_t, detector_through_s)
    if declaration_pending and last is not None:
        through = min(through, last.through_s)
    if solving:
        hold = through
    elif answer_due_s is not None:
        hold = answer_due_s
    elif holding:
        hold = math.inf
    else:
        hold = max(next_due_s, through + EPS_S)
    return Pace(through, hold, plan_id)


def flight_limit(t: float, pace: Pace | None, plan_seen: int) -> float:
    """How far the simulator at ``t`` may fly: ``t`` (it waits) until the replanner has taken every
    sample up to ``t`` and the simulator has the replanner's newest plan (``plan_seen``: the
    highest plan id it received, flown or refused); then the replanner's hold."""
    if pace is None or pace.through_s < t - EPS_S or plan_seen < pace.plan_id:
        return t
    return pace.hold_s


def chunk_end(phase: str, t: float, coast_end_s: float | None, step_s: float, coast_step_s: float) -> float:
    """Where a chunk from ``t`` ends at the latest: at the next multiple of ``step_s`` since launch
    in the burns; in the coast at the next multiple of ``coast_step_s`` (no thrust to watch there,
    so a longer chunk delays no declaration), at the coast's planned end at most (the burn that
    follows starts in chunks of ``step_s``).

    On a fixed grid, not ``step_s`` from wherever the last chunk ended: a hold ends a chunk at a
    sample set by a measured compute time, which a loaded machine moves by a sample or two, and
    every later chunk end (so the state a declaration's replan starts from) would move with it."""
    if phase == "coast" and coast_end_s is not None:
        if coast_end_s <= t + EPS_S:
            return t + EPS_S  # at the coast's end: one sample
        return min(_next_multiple(t, coast_step_s), coast_end_s)
    return _next_multiple(t, step_s)


def _next_multiple(t: float, step_s: float) -> float:
    """The first multiple of ``step_s`` after ``t`` (a ``t`` a rounding error short of one is on it)."""
    return (math.floor((t + TIME_TOL_S) / step_s) + 1.0) * step_s


def samples_to_fly(t: float, limit: float, end_s: float, dt: float) -> int:
    """Samples of ``dt`` to fly from ``t`` now: to the chunk's end ``end_s`` (:func:`chunk_end`) at
    most, and no further than the first sample at or after ``limit``; 0 while ``limit`` is not
    ahead."""
    if not limit > t + 1e-9:  # the replanner's "one sample on" is EPS_S ahead
        return 0
    span = min(end_s, limit) - t
    return max(1, math.ceil((span - TIME_TOL_S) / dt))
