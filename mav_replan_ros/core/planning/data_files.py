"""Where the package's shipped data lives (nominal plan, warm starts): ``mav_replan_ros/data`` in
a checkout, ``share/mav_replan_ros/data`` once installed (setup.py installs it there)."""

from __future__ import annotations

from pathlib import Path

from ..config.share import shipped_dir

DATA_DIR = shipped_dir("data", Path(__file__).resolve().parents[2] / "data")
