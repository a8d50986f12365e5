"""Golden reference images: the reference's output for every suite scene, cached in references/ and keyed by
subpixel bits, with a manifest and PNG metadata (scene hash, generator version, subpixel bits, tie rule)."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .imagefile import ImageFileError, read_image, write_image
from .reference import render
from .scene import Scene, scene_hash

GOLDEN_BITS = (4, 8)  # Mesa's drivers here snap to 4 (softpipe) and 8 (llvmpipe) bits
TIE_RULE = "top-left"
MANIFEST = "manifest.json"
UPDATE_MODES = ("missing", "changed", "all")
_UNSAFE = re.compile(r"[^A-Za-z0-9._/-]")


class GoldenError(RuntimeError):
    """A golden image that is missing, stale or unreadable; the message names the file and the fix."""


def default_references_dir() -> Path:
    """references/ of the checkout this package was installed from (editable install), else the working directory."""
    here = Path(__file__).resolve().parents[2] / "references"
    return here if here.is_dir() else Path.cwd() / "references"


def golden_path(root: Path, scene_id: str, bits: int) -> Path:
    safe = _UNSAFE.sub("_", scene_id).replace("..", "_")
    return root / f"{bits}bit" / f"{safe}.png"


@dataclass
class GoldenStore:
    root: Path

    def load(self, scene: Scene, bits: int) -> np.ndarray:
        """The golden image of a scene, checked against the scene's current hash."""
        path = golden_path(self.root, scene.id, bits)
        if not path.is_file():
            raise GoldenError(f"{path}: golden reference missing for {scene.id} ({bits} subpixel bits); "
                              f"run: glconform references update --missing")
        try:
            image, meta = read_image(path)
        except ImageFileError as e:
            raise GoldenError(f"{e}; regenerate it with: glconform references update --changed") from None
        want = scene_hash(scene)
        got = meta.get("glconform:scene_hash", "")
        if got != want:
            raise GoldenError(f"{path}: stale golden reference for {scene.id}: made for scene hash {got or '(none)'}, "
                              f"the scene now hashes to {want}; run: glconform references update --changed")
        if image.shape[:2] != (scene.height, scene.width):
            raise GoldenError(f"{path}: golden is {image.shape[1]}x{image.shape[0]}, the scene is "
                              f"{scene.width}x{scene.height}; run: glconform references update --changed")
        return image

    def write(self, scene: Scene, bits: int, image: np.ndarray) -> Path:
        path = golden_path(self.root, scene.id, bits)
        write_image(path, image, {"glconform:scene_id": scene.id, "glconform:scene_hash": scene_hash(scene),
                                  "glconform:generator": f"glconform {__version__}",
                                  "glconform:subpixel_bits": str(bits), "glconform:tie_rule": TIE_RULE})
        return path

    def status(self, scene: Scene, bits: int) -> str:
        """'ok', 'missing' or 'changed' (stale, unreadable or no longer what the reference renders)."""
        try:
            image = self.load(scene, bits)
        except GoldenError as e:
            return "missing" if "missing" in str(e) else "changed"
        return "ok" if np.array_equal(image, render(scene, bits, TIE_RULE)) else "changed"

    def update(self, scenes: list[Scene], mode: str = "missing", bits_list=GOLDEN_BITS) -> dict[str, int]:
        """Write goldens: `missing` only absent ones, `changed` also stale or differing ones, `all` every one."""
        if mode not in UPDATE_MODES:
            raise ValueError(f"mode {mode!r}; allowed values: {', '.join(UPDATE_MODES)}")
        counts = {"written": 0, "kept": 0}
        manifest = self.read_manifest()
        for bits in bits_list:
            entries = manifest.setdefault(str(bits), {})
            for scene in scenes:
                path = golden_path(self.root, scene.id, bits)
                needed = (mode == "all" or not path.is_file()
                          or (mode == "changed" and self.status(scene, bits) != "ok"))
                if needed:
                    self.write(scene, bits, render(scene, bits, TIE_RULE))
                    counts["written"] += 1
                else:
                    counts["kept"] += 1
                entries[scene.id] = {"file": str(path.relative_to(self.root)), "scene_hash": scene_hash(scene)}
        self.write_manifest(manifest)
        return counts

    def read_manifest(self) -> dict:
        path = self.root / MANIFEST
        if not path.is_file():
            return {}
        try:
            return json.loads(path.read_text())["references"]
        except (ValueError, KeyError) as e:
            raise GoldenError(f"{path}: unreadable manifest ({e}); rebuild it with: "
                              f"glconform references update --all") from None

    def write_manifest(self, entries: dict) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        data = {"generator": f"glconform {__version__}", "tie_rule": TIE_RULE,
                "references": {bits: dict(sorted(e.items())) for bits, e in sorted(entries.items())}}
        (self.root / MANIFEST).write_text(json.dumps(data, indent=1) + "\n")


def expected_image(scene: Scene, bits: int, store: GoldenStore | None) -> np.ndarray:
    """The reference image for a backend snapping to `bits`: the golden when bits has goldens, else rendered now."""
    if store is not None and bits in GOLDEN_BITS:
        return store.load(scene, bits)
    return render(scene, bits, TIE_RULE)
