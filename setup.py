"""ament_python-style setup for mav_replan_ros (installable with plain pip; no colcon needed)."""
from glob import glob

from setuptools import find_packages, setup

package_name = "mav_replan_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["data/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/nodes", glob("config/nodes/*.yaml")),
    ],
    install_requires=["numpy", "scipy", "clarabel", "PyYAML"],
    python_requires=">=3.10",
    zip_safe=False,
    maintainer="mav_replan_ros developers",
    description="Onboard trajectory replanning (SJTR) for a Mars ascent vehicle after a thrust-drop fault.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["mav-replan = mav_replan_ros.cli.main:main"]},
)
