"""A colcon package-discovery extension: the packages nested in a package.

colcon's crawl stops at the first directory it identifies as a package, so it never sees a
package inside another (this repository's ``msg_defs/mav_replan_msgs`` under the
``mav_replan_ros`` package). A package's ``colcon.pkg`` may list them under ``nested-packages``
(paths relative to the package); this extension adds them to whatever the other discovery
extensions found, so a plain ``colcon build`` builds them too, in dependency order.
Registered by this distribution's entry point ``colcon_core.package_discovery``: it is active
wherever the package is installed in the Python that runs colcon (``scripts/setup.sh`` does so).
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import yaml
from colcon_core.package_discovery import (
    PackageDiscoveryExtensionPoint,
    discover_packages,
    get_package_discovery_extensions,
    logger,
)
from colcon_core.package_identification import IgnoreLocationException, identify
from colcon_core.plugin_system import satisfies_version

KEY = "nested-packages"


def nested_paths(package_dir: Path) -> list[Path]:
    """The directories ``package_dir/colcon.pkg`` lists under ``nested-packages`` (none if the
    file is absent, unreadable or lists no strings)."""
    try:
        data = yaml.safe_load((package_dir / "colcon.pkg").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return []
    listed = data.get(KEY) if isinstance(data, dict) else None
    if not isinstance(listed, list):
        return []
    return [package_dir / p for p in listed if isinstance(p, str) and (package_dir / p).is_dir()]


class NestedPackageDiscovery(PackageDiscoveryExtensionPoint):
    """Discover the packages listed by the ``nested-packages`` of the packages found."""

    def __init__(self):
        super().__init__()
        satisfies_version(PackageDiscoveryExtensionPoint.EXTENSION_POINT_VERSION, "^1.0")

    def has_parameters(self, *, args):
        return None  # no arguments of its own: it takes part with whichever extensions are used

    def discover(self, *, args, identification_extensions):
        others = OrderedDict(
            (name, ext)
            for name, ext in get_package_discovery_extensions().items()
            if not isinstance(ext, NestedPackageDiscovery)
        )
        found = set()
        pending = list(discover_packages(args, identification_extensions, discovery_extensions=others))
        while pending:
            outer = pending.pop()
            for path in nested_paths(Path(outer.path)):
                try:
                    desc = identify(identification_extensions, str(path))
                except IgnoreLocationException:
                    continue
                if desc and desc not in found:
                    logger.info("Package '%s' nested in '%s'", path, outer.path)
                    found.add(desc)
                    pending.append(desc)
        return found
