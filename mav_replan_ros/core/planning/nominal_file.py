"""The nominal ascent as stored (``mav_replan_ros/data/nominal_ascent.json``, the plan contract):
its phases read back, the launch state it flies from and stage 1's nominal burn-out. Solving it
and flying it to a fault are :mod:`.nominal`'s; this module reads it without a solver or an
integrator, for what only needs its timing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..model.propulsion import stage1_burn_time
from ..scp.problem import FaultState
from .burn_phase import BurnPhase
from .data_files import DATA_DIR

DATA_FILE = DATA_DIR / "nominal_ascent.json"


def launch_state(cfg: Config) -> FaultState:
    """At rest on the rotating surface at t = 0: v0 = omega x r0 (docs/problem.md, 'Launch and target')."""
    r0 = cfg.mission.launch_r
    return FaultState(0.0, r0, np.cross(cfg.mars.omega_vec, r0), cfg.vehicle.liftoff_mass, 1.0, 0.0)


def load_nominal_phases(g0: float, path: Path = DATA_FILE) -> list[BurnPhase]:
    """The nominal plan's phases as :class:`BurnPhase` objects (g0 [m/s^2]: Isp to mass flow)."""
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(f"nominal ascent file {path} is missing: run 'mav-replan nominal'") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"nominal ascent file {path} is not valid JSON: {exc}") from None
    return [
        BurnPhase.from_record(
            p["name"],
            p["t_s"],
            p["thrust_N"],
            p["isp_s"],
            np.asarray(p["u"], float) if "u" in p else None,
            p.get("drop_mass_kg", 0.0),
            g0,
        )
        for p in d["phases"]
    ]


def stage1_burnout_time(cfg: Config) -> float:
    """Nominal stage-1 burn-out, set by the propellant: 62.57 s (docs/problem.md, 'Vehicle')."""
    return stage1_burn_time(cfg, cfg.vehicle.stage1.propellant, 1.0)
