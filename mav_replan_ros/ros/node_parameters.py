"""Every node's ROS parameters, declared once with their descriptors.

The values live in the ROS 2 params files ``config/nodes/<node>.yaml`` (the format
``--ros-args --params-file`` reads), keyed ``/**/<node>`` so that they apply in any namespace;
this module declares what each parameter is: its
description, its range and whether it may change in flight. :func:`declare` declares a node's
parameters with the file's values as defaults and a ``ParameterDescriptor`` each, so rclpy itself
refuses an out-of-range value, a wrong type or a change to a read-only parameter, whether it comes
from ``-p``, a params file or the ``set_parameters`` service. A file key this module does not
declare, or a declared parameter the file lacks, is an error (:func:`defaults`).

The detector's thresholds are the exception: their values and bounds are ``config/detector.yaml``
and its schema (shared with the ROS-free closed loop), declared here from that schema. So are the
simulator's IMU rate and noise (:func:`imu_params`): the core's ``IMU_RATE_HZ`` and
``config/dispersions.yaml``'s ``imu.noise_m_s2``, the values the ROS-free closed loop flies.

Read-only: whatever the node reads once, at configure, is read-only (a change would be
accepted and silently not take effect). The replanner's timing parameters (``lead_s``,
``expected_solve_s``, ``stale_after_s``, ``cadence_s``) are among them: an outside process must not
retune the guidance in flight.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from ..core.config.declarations import DetectorSettings
from ..core.config.loader import default_config_dir, load_dispersion_settings
from ..core.errors import InputError
from ..core.flight.dispersions import IMU_RATE_HZ

INT_MAX = 2**31 - 1


@dataclass(frozen=True)
class Param:
    """One parameter: what it is, its range (inclusive; None: any) and whether it is read-only."""

    description: str
    range: tuple[float, float] | None = None
    read_only: bool = True

    def descriptor(self, name: str, value) -> ParameterDescriptor:
        d = ParameterDescriptor(name=name, description=self.description, read_only=self.read_only)
        if self.range is not None and isinstance(value, bool):
            raise InputError(f"parameter {name}: a range on a boolean")
        if self.range is not None and isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(self.range[0]), to_value=int(self.range[1]), step=1)]
        elif self.range is not None and isinstance(value, float):
            d.floating_point_range = [
                FloatingPointRange(from_value=float(self.range[0]), to_value=float(self.range[1]), step=0.0)
            ]
        return d


# rclpy declares use_sim_time on every node; :func:`declare` sets it from the params file
CLOCK = {
    "use_sim_time": Param(
        "run on /clock (sim time): timers of sim time, stamps and /diagnostics (ros/sim_clock.py)", read_only=False
    )
}

SHARED = CLOCK | {
    "config_dir": Param("configuration directory (empty: the package's config/)"),
    "key_file": Param(
        "the file holding the HMAC key of the run's signed messages (mode 0600, this user's; empty: no key)"
    ),
}

MANAGED = {
    "autostart": Param(
        "configure and activate at construction (a node used on its own); a launch drives the lifecycle instead"
    )
}

SIMULATOR = (
    SHARED
    | MANAGED
    | {
        "real_time_factor": Param("sim seconds per wall second", (0.01, 1000.0)),
        "imu_bias_mps2": Param("IMU bias added on each axis [m/s^2]", (-10.0, 10.0)),
        "drag_scale": Param("truth air density / the planner's (1: the same)", (0.0, 10.0)),
        "seed": Param("seed of the dispersion draws, IMU noise and navigation error", (0, INT_MAX)),
        "enable_fault_injection": Param("accept /mav/inject_fault"),
        "tick_hz": Param("wall rate of the simulator's timer [Hz]", (1.0, 1000.0)),
        "max_sim_time_s": Param("the flight ends here at the latest [s of sim time]", (1.0, 100000.0)),
        "wait_for_subscribers": Param("hold the clock at 0 until this many /mav/state subscribers", (0, 100)),
        "wait_for_nav_subscribers": Param("hold the clock at 0 until this many /mav/nav_state subscribers", (0, 100)),
        "wait_for_injection": Param("hold the clock at 0 until the fault injection has arrived"),
        "start_timeout_s": Param(
            "give up waiting for subscribers and the injection after this [s of wall time]", (0.0, 3600.0)
        ),
        "lockstep": Param(
            "fly as fast as the CPU allows, never past the replanner's pace (runtime/lockstep.py); real_time_factor "
            "unused"
        ),
        "lockstep_step_s": Param("a lockstep chunk [s]: chunks end on its multiples since launch", (0.01, 100.0)),
        "lockstep_coast_step_s": Param(
            "a lockstep chunk in the coast [s] (its own grid; to the coast's planned end at most)", (0.01, 1000.0)
        ),
        "lockstep_timeout_s": Param(
            "fly a lockstep chunk anyway after this long without the replanner's leave [s of wall time]", (0.1, 3600.0)
        ),
        "dispersions": Param("truth-model dispersions: none | default | a dispersions YAML file"),
        "freshness_s": Param(
            "a signed plan or injection is taken only when stamped within this of the vehicle's time [s of sim time]",
            (0.1, 600.0),
        ),
        "nav_bound_m": Param(
            "a navigation state on /mav/nav_state further than this from the vehicle is refused and counted [m]",
            (1.0, 1e7),
        ),
    }
)

SIMULATOR_IMU = {  # plus SIMULATOR's: declared from the core (imu_params), not the params file
    "imu_rate_hz": Param("IMU and state sample rate [Hz]", (1.0, 1000.0)),
    "imu_noise_mps2": Param("IMU white noise, 1 sigma per axis [m/s^2], when the dispersions draw none", (0.0, 10.0)),
}

DETECTOR = (
    SHARED
    | MANAGED
    | {  # plus DetectorSettings' fields (detector_params)
        "repeat_s": Param("the current declaration is published again every this [s of wall time]", (0.01, 60.0)),
        "lockstep": Param(
            "a lockstep graph: state and IMU taken reliably, every sample processed said on mav/lockstep/detector"
        ),
    }
)

REPLANNER = (
    SHARED
    | MANAGED
    | {
        "warm_up": Param(
            "run one solve (paper case 2's fault) at configure: its time sizes the first fault replan's look-ahead"
        ),
        "stale_after_s": Param("no replan from a state older than this x the sim rate [s of wall time]", (0.01, 60.0)),
        "lead_s": Param("the shortest look-ahead [s of sim time]", (0.0, 60.0)),
        "expected_solve_s": Param("the solve time expected before any was measured [s of wall time]", (0.0, 60.0)),
        "lockstep": Param(
            "a lockstep graph: the simulator waits for this node's pace on mav/lockstep/replanner (compute_scale 0 "
            "means 1)"
        ),
        "compute_scale": Param(
            "a replan takes effect no earlier than this x its compute time after its state [s of sim time per s]: "
            "a flight computer this many times slower (0: off, when it comes)",
            (0.0, 1000.0),
        ),
        "cadence_s": Param(
            "periodic replans in the burns every this [s of sim time] (0: guidance.yaml's)", (0.0, 600.0)
        ),
        "warm_start": Param("warm start of the solver child: neighbour | network | none"),
        "max_iterations": Param("SCP iteration limit (0: solver.yaml's)", (0, 10000)),
        "time_budget_s": Param("solve time budget [s] (0: solver.yaml's)", (0.0, 600.0)),
        "solver_process": Param("solve in a child process (false: in the node, for tests)"),
        "solver_start_s": Param("wait this long for the solver child's start-up [s]", (0.0, 600.0)),
        "liveliness_heartbeat": Param("assert the plan publisher's liveliness from a timer (one-process graphs)"),
        "detector_name": Param(
            "the name of the only node whose fault events are acted on (relative: in this node's namespace)"
        ),
        "freshness_s": Param(
            "a signed state or fault event is taken only when stamped within this of the newest state's [s of sim "
            "time]",
            (0.1, 600.0),
        ),
    }
)

SCENE = SHARED | {
    "plan_samples": Param("poses per planned path", (2, 100000)),
    "track_period_s": Param("one flown-track pose per this [s of sim time]", (0.01, 3600.0)),
    "publish_period_s": Param("the scene is republished every this [s of wall time]", (0.1, 3600.0)),
    "max_track_points": Param("the flown track keeps at most this many poses", (2, 1000000)),
    "ring_points": Param("points per orbit ring", (8, 100000)),
}

RECORDER = (
    CLOCK
    | MANAGED
    | {
        "output": Param("the MCAP file written"),
        "chunk_size": Param("MCAP chunk size [bytes]", (1024, 2**30)),
        "flush_period_s": Param("the chunk in progress is written out every this [s of sim time]", (0.01, 60.0)),
        "metadata_json": Param("the run's parameters, stored as MCAP metadata (JSON)"),
        "foxglove_port": Param(
            "live Foxglove WebSocket server on 127.0.0.1 at this port (0: any free one; -1: none)", (-1, 65535)
        ),
    }
)

# file name (config/nodes/<name>.yaml) -> (node name, declarations)
NODES = {
    "simulator": ("mav_simulator", SIMULATOR),
    "detector": ("mav_fault_detector", DETECTOR),
    "replanner": ("mav_replanner", REPLANNER),
    "scene": ("mav_scene", SCENE),
    "recorder": ("mav_recorder", RECORDER),
}


def params_file(node: str, config_dir: str | Path | None = None) -> Path:
    """``<config>/nodes/<node>.yaml``."""
    return Path(config_dir or default_config_dir()) / "nodes" / f"{node}.yaml"


def defaults(node: str, config_dir: str | Path | None = None) -> dict:
    """The values of ``node``'s params file, checked against its declarations (InputError)."""
    path = params_file(node, config_dir)
    name, decl = NODES[node]
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"params file {path}: {exc}") from None
    values = ((data or {}).get(f"/**/{name}") or {}).get("ros__parameters") if isinstance(data, dict) else None
    if not isinstance(values, dict):
        raise InputError(f"params file {path}: no '/**/{name}: ros__parameters:' mapping")
    unknown, missing = sorted(set(values) - set(decl)), sorted(set(decl) - set(values))
    if unknown or missing:
        raise InputError(
            f"params file {path}: "
            + "; ".join(
                x
                for x in (
                    f"undeclared {', '.join(unknown)}" if unknown else "",
                    f"missing {', '.join(missing)}" if missing else "",
                )
                if x
            )
        )
    return values


def detector_params(cfg_detector) -> dict[str, tuple[object, Param]]:
    """The detector settings as parameters: config/detector.yaml's values, its schema's bounds."""
    out = {}
    for f in dataclasses.fields(DetectorSettings):
        spec = f.metadata["config"]
        lo = spec.ge if spec.ge is not None else (math.nextafter(spec.gt, math.inf) if spec.gt is not None else -1e308)
        hi = spec.le if spec.le is not None else (math.nextafter(spec.lt, -math.inf) if spec.lt is not None else 1e308)
        value = getattr(cfg_detector, f.name)
        if isinstance(value, int):
            lo, hi = math.ceil(lo), min(math.floor(hi), INT_MAX)
        out[f.name] = (value, Param(f"config/detector.yaml {spec.path[-1]}", (lo, hi)))
    return out


def imu_params(config_dir: str | Path | None = None) -> dict[str, tuple[object, Param]]:
    """The simulator's IMU rate and noise as parameters: ``IMU_RATE_HZ`` and ``config_dir``'s
    dispersions.yaml ``imu.noise_m_s2`` (the package's where that file cannot be read: the
    configure, which reads the configuration, then fails with the reason)."""
    try:
        noise = load_dispersion_settings(Path(config_dir or default_config_dir()) / "dispersions.yaml").imu_noise
    except InputError:
        noise = load_dispersion_settings(default_config_dir() / "dispersions.yaml").imu_noise
    values = {"imu_rate_hz": IMU_RATE_HZ, "imu_noise_mps2": float(noise)}
    return {k: (values[k], p) for k, p in SIMULATOR_IMU.items()}


def parameter_reader(node) -> Callable[[str], Any]:
    """``name`` -> the value of ``node``'s declared parameter ``name`` (the nodes' ``g``)."""
    return lambda name: node.get_parameter(name).value


def declare(node, which: str, overrides: dict, extra: dict[str, tuple[object, Param]] | None = None) -> None:
    """Declare ``which``'s parameters on ``node``: the params file's values (``extra``: more, with
    their values), replaced by ``overrides`` (the in-process launcher's), each with its descriptor.
    An unknown override, or a value rclpy refuses, is an InputError naming the parameter."""
    decl = {k: (v, NODES[which][1][k]) for k, v in defaults(which).items()} | (extra or {})
    if unknown := sorted(set(overrides) - set(decl)):
        raise InputError(f"{NODES[which][0]}: unknown parameter(s) {', '.join(unknown)}")
    given = getattr(node, "_parameter_overrides", {}) or {}
    for name, (value, p) in decl.items():
        value = overrides.get(name, value)
        if name == "use_sim_time":  # declared by rclpy itself; a -p or --params-file value is taken already
            if name not in given:
                node.set_parameters([Parameter(name, value=bool(value))])
            continue
        try:
            node.declare_parameter(name, value, p.descriptor(name, value))
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise InputError(f"{NODES[which][0]}: parameter {name}: {' '.join(str(exc).split())}") from None
    # rclpy ignores a -p or params-file value for a name never declared: a typo would go unseen
    if stray := sorted(
        k for k in given if k not in decl and k != "use_sim_time" and not k.startswith("qos_overrides.")
    ):
        raise InputError(
            f"{NODES[which][0]}: unknown parameter(s) {', '.join(stray)} (declared: config/nodes/{which}.yaml)"
        )
