"""The documented shapes of scene ids and run ids, and the one check that a path built from them stays in its root.

A scene id is one or more `/`-separated segments, each starting with a letter or digit and going on with letters,
digits, `.`, `_` or `-` (so no empty, `.` or `..` segment, no leading `/`, no backslash); a run id is one such
segment. Every path built from an id (run directories, golden references, a run's image folders) goes through
`contained`, which refuses anything that would resolve outside its root (a symlink pointing out included).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from ..scene.fields import shown
from ..scene.model import ID_SEGMENT, MAX_ID_LENGTH, SCENE_ID_PATTERN  # noqa: F401 (the scene id, defined once)

RUN_ID_PATTERN = ID_SEGMENT  # one segment of a scene id: a run id names one directory
_RUN_ID = re.compile(RUN_ID_PATTERN)


class IdError(ValueError):
    """An id of the wrong shape, or a path that would leave its root; one line naming both."""


def check_unique_ids(scenes) -> None:
    """A selection of scenes names each id once (two scenes with one id would share every file and result)."""
    seen: set[str] = set()
    for scene in scenes:
        if scene.id in seen:
            raise IdError(f"scene id {shown(scene.id)} is used by two scenes; each scene needs its own id")
        seen.add(scene.id)


def check_run_id(run_id: str) -> str:
    if not _RUN_ID.fullmatch(run_id) or len(run_id) > MAX_ID_LENGTH:
        raise IdError(f"run id {shown(run_id)}: allowed: one name of letters, digits, '.', '_', '-' starting "
                      f"with a letter or digit ({RUN_ID_PATTERN}), no '/'")
    return run_id


def contained(root: str | Path, relative: str | Path) -> Path:
    """root / relative, refusing a relative part that is absolute or resolves (through `..` or links) outside root."""
    root = Path(root)
    relative = Path(relative)
    if relative.is_absolute() or ".." in relative.parts:
        raise IdError(f"{shown(str(relative))}: a path inside {root} may not be absolute or contain '..'")
    path = root / relative
    if _link_below(str(root), relative.parts):  # else it resolves to realpath(root) / relative, inside
        base, resolved = os.path.realpath(root), os.path.realpath(path)  # a run checks thousands: strings
        if resolved != base and not resolved.startswith(os.path.join(base, "")):
            raise IdError(f"{path}: resolves to {resolved}, outside {base}")
    return path


def _link_below(root: str, parts: tuple[str, ...]) -> bool:
    """Whether a component of root/parts below root is a symbolic link (or cannot be looked at): without `..`,
    only a link can lead a relative path out of its root. One lstat per component, where realpath makes one per
    component of the whole path, twice."""
    here = root
    for part in parts:
        here = os.path.join(here, part)
        try:
            if stat.S_ISLNK(os.lstat(here).st_mode):
                return True
        except FileNotFoundError:  # nothing exists below a missing component
            return False
        except OSError:
            return True
    return False
