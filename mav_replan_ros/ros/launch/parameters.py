"""A scenario as the nodes' ROS parameters, and those as a command line's ``--ros-args``."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from .scenario import GraphScenario


def node_parameters(sc: GraphScenario, mcap: Path, key_path: Path | None = None) -> dict:
    """Node name -> its parameters for the scenario (the recorder writes ``mcap``; the nodes that
    sign or check read the run's key from the file ``key_path``)."""
    keyed = {"key_file": str(key_path)} if key_path is not None else {}
    meta = json.dumps(asdict(sc))
    dispersions = sc.dispersions if sc.dispersions in ("none", "default") else str(Path(sc.dispersions).resolve())
    return {
        "simulator": {
            "wait_for_injection": sc.t_fail_s is not None,
            "real_time_factor": float(sc.real_time_factor),
            "imu_rate_hz": float(sc.sample_rate_hz),
            "seed": int(sc.seed),
            **({"imu_noise_mps2": float(sc.imu_noise_mps2)} if sc.imu_noise_mps2 is not None else {}),
            "imu_bias_mps2": float(sc.imu_bias_mps2),
            "drag_scale": float(sc.drag_scale),
            "enable_fault_injection": sc.t_fail_s is not None,
            "dispersions": dispersions,
            "lockstep": bool(sc.lockstep),
        }
        | keyed,
        "detector": {"lockstep": bool(sc.lockstep)} | keyed,
        "scene": dict(keyed),
        "replanner": {
            "lead_s": float(sc.lead_s),
            "cadence_s": float(sc.cadence_s),
            "compute_scale": float(sc.compute_scale),
            "lockstep": bool(sc.lockstep),
            "warm_start": sc.warm_start,
        }
        | keyed,
        "recorder": {"output": str(mcap), "metadata_json": meta},
    }


def ros_args(p: dict, params_file: Path | None = None) -> list[str]:
    """``--ros-args [--params-file FILE] -p name:=value ...`` (booleans lower case, JSON-looking
    strings quoted; a ``-p`` wins over the file)."""
    out = ["--ros-args"] + (["--params-file", str(params_file)] if params_file is not None else [])
    for k, v in p.items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        elif isinstance(v, str):
            v = json.dumps(v) if (v.startswith("{") or v == "") else v
        out += ["-p", f"{k}:={v}"]
    return out
