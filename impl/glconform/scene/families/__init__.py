"""The parameterized scene families of the conformance suite: lines, triangles, lighting.

Every scene is generated deterministically (fixed seeds, a portable generator), has a stable readable id whose
first component is its family and second its sub-group (e.g. lines/octant3/slope0.37/offset0.25-0.50), a one-line
description and the parameters that produced it.
"""

from __future__ import annotations

from functools import lru_cache

from ..model import Scene
from . import lighting, lines, triangles

_FAMILIES = {"lines": lines.scenes, "triangles": triangles.scenes, "lighting": lighting.scenes}


def family_names() -> list[str]:
    return list(_FAMILIES)


def scenes_for(family: str) -> list[Scene]:
    """The scenes of one family, in a stable order (a new list; the scenes are immutable and built once)."""
    if family not in _FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; allowed values: {', '.join(_FAMILIES)}")
    return list(_built(family))


@lru_cache(maxsize=None)
def _built(family: str) -> tuple[Scene, ...]:
    # the generators are deterministic and take up to half a second (lighting); a process asks many times
    return tuple(_FAMILIES[family]())


def all_scenes() -> list[Scene]:
    """Every family's scenes, in a stable order (ids are unique across families)."""
    return [s for family in _FAMILIES for s in scenes_for(family)]


__all__ = ["all_scenes", "family_names", "scenes_for"]
