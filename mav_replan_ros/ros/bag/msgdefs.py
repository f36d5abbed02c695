"""Full ROS 2 message definitions (ros2msg, dependencies appended) for MCAP schemas, from the
.msg files the interface packages install under <prefix>/share/<pkg>/msg/."""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

BUILTIN = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}


def _find(pkg: str, name: str) -> Path:
    for base in [Path(sys.prefix) / "share"] + [Path(p) / "share" for p in sys.path if p.endswith("site-packages")]:
        f = base / pkg / "msg" / f"{name}.msg"
        if f.exists():
            return f
    raise FileNotFoundError(f"message definition {pkg}/msg/{name} not found")


def _deps(pkg: str, text: str) -> list[tuple[str, str]]:
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        base = line.split()[0].split("[")[0].split("<")[0]  # constants ("uint8 X=1") are builtin
        if base in BUILTIN:
            continue
        if "/" in base:
            parts = base.split("/")
            out.append((parts[0], parts[-1]))
        else:
            out.append((pkg, base))
    return out


@cache
def full_text(type_name: str) -> str:
    """'pkg/msg/Type' -> its definition followed by every dependency's (MCAP ros2msg encoding)."""
    pkg, _, name = type_name.split("/")
    main = _find(pkg, name).read_text()
    seen, order = set(), []

    def walk(p, text):
        for dp, dn in _deps(p, text):
            if (dp, dn) in seen:
                continue
            seen.add((dp, dn))
            t = _find(dp, dn).read_text()
            order.append((dp, dn, t))
            walk(dp, t)

    walk(pkg, main)
    parts = [main.rstrip("\n")]
    for dp, dn, t in order:
        parts.append("=" * 80 + f"\nMSG: {dp}/{dn}\n" + t.rstrip("\n"))
    return "\n".join(parts) + "\n"
