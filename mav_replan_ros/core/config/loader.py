"""Reading ``config/``: where it lives, one YAML mapping per file, and the validated :class:`Config`."""

from __future__ import annotations

import dataclasses
import os
import typing
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError
from .declarations import Config, DispersionSettings
from .schema import validate_mapping
from .share import shipped_dir


def default_config_dir() -> Path:
    """Where the YAML lives: $MAV_REPLAN_CONFIG, else the checkout's ``config/`` when run from
    one, else the installed share directory's (:func:`.share.shipped_dir`), from any working directory."""
    env = os.environ.get("MAV_REPLAN_CONFIG")
    if env:
        return Path(env)
    return shipped_dir("config", Path(__file__).resolve().parents[3] / "config")


def read_yaml_mapping(path: Path, label: str, not_found: str, empty_ok: bool = False) -> dict:
    """A YAML file that must hold a mapping (an empty file is {} if ``empty_ok``); every failure
    is an InputError naming ``label``."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise InputError(not_found) from None
    except yaml.YAMLError as exc:
        raise InputError(f"{label} is not valid YAML: {exc}") from None
    if data is None and empty_ok:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{label} must hold a mapping")
    return data


def load_config(directory: str | os.PathLike | None = None) -> Config:
    """Load and validate every file :class:`Config` declares, in its field order (a file may refer
    to the values of the files before it, e.g. the target radius to ``mars.radius``)."""
    d = Path(directory) if directory is not None else default_config_dir()
    hints = typing.get_type_hints(Config)
    loaded: dict[str, Any] = {}
    for f in dataclasses.fields(Config):
        path = d / f.metadata["file"]
        data = read_yaml_mapping(path, f"configuration file {path}", f"configuration file not found: {path}")
        loaded[f.name] = validate_mapping(hints[f.name], data, str(path), context=loaded)
    return Config(**loaded)


def load_dispersion_settings(path: str | os.PathLike) -> DispersionSettings:
    """A dispersion file other than config/dispersions.yaml (the same keys, other sigmas), validated
    against the same schema (``--dispersions FILE``, a scenario's ``dispersions: FILE``)."""
    p = Path(path)
    data = read_yaml_mapping(p, f"dispersion file {p}", f"dispersion file not found: {p}")
    return validate_mapping(DispersionSettings, data, str(p))
