"""Flights flown again as variants of a Monte Carlo run, shared by the benchmarks that do so
(``knowledge_oracle.py``, ``look_ahead_horizon.py``): what a flight achieved, and one variant's
flights flown on a worker pool and kept, so that a rerun flies only what is not there yet."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from multiprocessing import Pool
from pathlib import Path


def achieved(f: dict) -> str:
    """The type a flight achieved: its decided type when reached, D otherwise."""
    return f["orbit_type"] if f["orbit_type"] == "D" or f["reached"] else "D"


def _kept(path: Path, ids: list[int]) -> list[dict] | None:
    """The flight records ``path`` holds when they are exactly the flights ``ids``; None when not
    (no file, an unreadable one, other flights)."""
    try:
        flights = json.loads(path.read_text())
        return flights if {f["index"] for f in flights} == set(ids) else None
    except (OSError, ValueError, TypeError, KeyError):
        return None


def kept_flights(path: Path, label: str, ids: list[int], fly: Callable, jobs: list, workers: int) -> list[dict]:
    """The flight records kept in ``path`` for the flights ``ids``; else ``jobs`` flown by ``fly``
    on ``workers`` processes (progress on stderr as ``label``) and kept there (written whole, by a
    rename, so an interrupted variant is flown again)."""
    if (flights := _kept(path, ids)) is not None:
        return flights
    flights = []
    with Pool(workers) as pool:
        for part in pool.imap_unordered(fly, jobs):
            flights += part
            print(f"{label}: {len(flights)}/{len(ids)} flights", file=sys.stderr, flush=True)
    tmp = path.with_suffix(".part")
    tmp.write_text(json.dumps(flights))
    os.replace(tmp, path)
    return flights
