"""ament_python setup for mav_replan_ros: built by colcon in a workspace, or installed with plain
pip (editable, by scripts/setup.sh). The installed package finds ``config/`` and ``data/`` in
``share/mav_replan_ros``; the node executables go to ``lib/mav_replan_ros`` (setup.cfg), the
command line ``mav-replan`` to ``bin``."""

import os
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.install_scripts import install_scripts

package_name = "mav_replan_ros"
CLI = "mav-replan"
NODES = ("simulator", "detector", "replanner", "recorder", "scene")


def tree(src: str, dest: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under ``src`` at ``dest``, subfolders kept."""
    out = []
    for folder, _dirs, files in sorted(os.walk(src)):
        files = sorted(os.path.join(folder, f) for f in files)
        if files:
            out.append((os.path.normpath(os.path.join(dest, os.path.relpath(folder, src))), files))
    return out


class InstallScripts(install_scripts):
    """setup.cfg installs the scripts in lib/mav_replan_ros, where ROS tools look for a package's
    executables; the command line goes on to the prefix's bin/, which is on PATH."""

    def write_script(self, script_name, contents, mode="t", *ignored):
        lib_dir = os.path.normpath(self.install_dir)
        if script_name != CLI or os.path.basename(lib_dir) != package_name:
            return super().write_script(script_name, contents, mode, *ignored)
        self.install_dir = os.path.join(os.path.dirname(os.path.dirname(lib_dir)), "bin")
        try:
            return super().write_script(script_name, contents, mode, *ignored)
        finally:
            self.install_dir = lib_dir


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        *tree("config", "share/" + package_name + "/config"),
        (
            "share/" + package_name + "/data",
            sorted(glob("mav_replan_ros/data/*.npz") + glob("mav_replan_ros/data/*.json")),
        ),
    ],
    install_requires=["numpy", "scipy", "clarabel", "PyYAML"],
    python_requires=">=3.10",
    zip_safe=False,
    maintainer="mav_replan_ros developers",
    description="Onboard trajectory replanning (SJTR) for a Mars ascent vehicle after a thrust-drop fault.",
    license="Apache-2.0",
    cmdclass={"install_scripts": InstallScripts},
    entry_points={
        "console_scripts": [f"{CLI} = mav_replan_ros.cli.main:main"]
        + [f"{node} = mav_replan_ros.ros.nodes.{node}:main" for node in NODES],
        # colcon finds msg_defs/mav_replan_msgs through colcon.pkg's nested-packages
        "colcon_core.package_discovery": ["nested_packages = mav_replan_colcon:NestedPackageDiscovery"],
    },
)
