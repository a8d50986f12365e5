"""The parameterized scene families of the conformance suite: lines, triangles, lighting.

Every scene is generated deterministically (fixed seeds, a portable generator), has a stable readable id whose
first component is its family and second its sub-group (e.g. lines/octant3/slope0.37/offset0.25-0.50), a one-line
description and the parameters that produced it.
"""

from __future__ import annotations

from ..model import Scene
from . import lighting, lines, triangles

_FAMILIES = {"lines": lines.scenes, "triangles": triangles.scenes, "lighting": lighting.scenes}


def family_names() -> list[str]:
    return list(_FAMILIES)


def scenes_for(family: str) -> list[Scene]:
    """The scenes of one family, in a stable order."""
    try:
        build = _FAMILIES[family]
    except KeyError:
        raise ValueError(f"unknown scene family {family!r}; allowed values: {', '.join(_FAMILIES)}") from None
    return build()


def all_scenes() -> list[Scene]:
    """Every family's scenes, in a stable order (ids are unique across families)."""
    return [s for family in _FAMILIES for s in scenes_for(family)]


__all__ = ["all_scenes", "family_names", "scenes_for"]
