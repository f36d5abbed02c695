"""The flight phases in flight order (paper Section II-A): stage 1's ascent, the coast, and
stage 2's orbit burn. A replan from a state in one of them flies it and those after it."""

from __future__ import annotations

FLIGHT_PHASES: tuple[str, ...] = ("ascent", "coast", "orbit")


def remaining_from(phase: str) -> tuple[str, ...]:
    """The phases still to fly from a state in ``phase``, in flight order."""
    return FLIGHT_PHASES[FLIGHT_PHASES.index(phase) :]
