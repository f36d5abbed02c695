"""Fault states from the user's three sources: a paper case, a fault on the nominal ascent, a file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..scp.problem import FaultState, validate_fault
from .nominal import fault_on_nominal


def fault_from_case(cfg: Config, number: int) -> FaultState:
    if number not in cfg.cases:
        raise InputError(f"unknown case {number}: the reference cases are {', '.join(map(str, sorted(cfg.cases)))}")
    c = cfg.cases[number]
    fs = FaultState(c.t_fail, c.r.copy(), c.v.copy(), c.m, c.eta, c.t_fail)
    validate_fault(cfg, fs)
    return fs


STATE_FILE_MAX_BYTES = 64 * 1024  # a state file is a few hundred bytes; anything larger is not one
JSON_MAX_DEPTH = 8  # the state object nests two levels (object, then a vector)
JSON_MAX_NUMBER_CHARS = 40  # a float64 written in full needs 24 characters


def read_json_bounded(path: str | Path, what: str, max_bytes: int = STATE_FILE_MAX_BYTES):
    """Parse a small JSON file with bounded reads: a size cap (read at most max_bytes + 1 bytes,
    so /dev/zero or a FIFO cannot grow memory), UTF-8 only, a nesting limit and a limit on the
    length of each number, so no input can cost more than a bounded amount of work. Raises
    :class:`InputError` with one line for every failure."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"{what} {path} is a directory") from None
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror}") from None
    if len(raw) > max_bytes:
        raise InputError(f"{what} {path} is larger than {max_bytes // 1024} KiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {path} is not UTF-8 text (byte {exc.start})") from None
    _check_nesting(text, path, what)

    def bounded_number(token: str) -> float:
        if len(token) > JSON_MAX_NUMBER_CHARS:
            raise InputError(
                f"{what} {path} holds a number of {len(token)} characters (at most {JSON_MAX_NUMBER_CHARS})"
            )
        return float(token)

    def constant(name: str):
        raise InputError(f"{what} {path}: non-finite value {name} (NaN and Infinity are refused)")

    try:
        return json.loads(text, parse_int=bounded_number, parse_float=bounded_number, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise InputError(f"{what} {path} is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:  # pragma: no cover - _check_nesting bounds the depth first
        raise InputError(f"{what} {path} nests too deeply") from None


def _check_nesting(text: str, path: str | Path, what: str) -> None:
    """Refuse nesting deeper than JSON_MAX_DEPTH before the (recursive) parser sees the text.
    Brackets inside strings are counted too, which can only refuse a state file, never admit one."""
    depth = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            if depth > JSON_MAX_DEPTH:
                raise InputError(f"{what} {path} nests deeper than {JSON_MAX_DEPTH} levels")
        elif ch in "]}":
            depth -= 1


def fault_from_file(cfg: Config, path: str | Path) -> FaultState:
    """Read a JSON object with t_s, r_m [3], v_mps [3], m_kg, eta (and optionally t_fail_s)."""
    d = read_json_bounded(path, "state file")
    if not isinstance(d, dict):
        raise InputError(f"state file {path} must hold a JSON object")
    missing = [k for k in ("t_s", "r_m", "v_mps", "m_kg", "eta") if k not in d]
    if missing:
        raise InputError(f"state file {path} lacks {', '.join(missing)}")

    def number(key):
        val = d[key]
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise InputError(f"state file {path}: '{key}' must be a number, got {val!r}")
        return float(val)

    def vector(key):
        val = d[key]
        if (
            not isinstance(val, list)
            or len(val) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in val)
        ):
            raise InputError(f"state file {path}: '{key}' must be a list of 3 numbers")
        return np.asarray(val, float)

    t = number("t_s")
    fs = FaultState(
        t, vector("r_m"), vector("v_mps"), number("m_kg"), number("eta"), number("t_fail_s") if "t_fail_s" in d else t
    )
    validate_fault(cfg, fs)
    return fs


def fault_from_nominal(cfg: Config, t_fail: float, eta: float) -> FaultState:
    if not math.isfinite(eta) or not 0.0 <= eta <= 1.0:
        raise InputError(f"eta must be in [0, 1], got {eta:g}")
    fs = fault_on_nominal(cfg, t_fail, eta)
    validate_fault(cfg, fs)
    return fs
