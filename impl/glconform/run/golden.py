"""Golden reference images: the reference's output for every suite scene, cached in references/ and keyed by
subpixel bits and tie rule, with a manifest and PNG metadata (scene hash, generator version, subpixel bits, tie
rule). Both tie rules are kept because GL mandates none: a run compares each backend with the reference drawn by the
fill convention that backend was found to use (glconform.convention)."""

from __future__ import annotations

import errno
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..atomic import atomic_write_text
from ..imagefile import ImageFileError, read_image, write_image
from ..objectmemo import BoundedMemo, ObjectMemo
from ..reference import DEFAULT_READING, Reading, render
from ..reference.lighting import reading_matters
from ..reference.triangles import TIE_RULES
from ..scene import Scene, scene_hash
from .ids import contained
from .manifest import lock_manifest, parse_manifest, manifest_text

GOLDEN_BITS = (4, 8)  # Mesa's drivers here snap to 4 (softpipe) and 8 (llvmpipe) bits
TIE_RULE = "top-left"  # the default fill convention
GOLDEN_TIE_RULES = TIE_RULES
MANIFEST = "manifest.json"
UPDATE_MODES = ("missing", "changed", "all")


class GoldenError(RuntimeError):
    """A golden image that is missing, stale or unreadable; the message names the file and the fix."""


def default_references_dir() -> Path | None:
    """The golden store the checkout this package was imported from pins (its [tool.glconform] references); None
    for an installed package (see run.paths)."""
    from .paths import checkout_paths
    return checkout_paths().references


def golden_key(bits: int, tie_rule: str = TIE_RULE) -> str:
    """The folder (and manifest key) of one set: "8bit" for the default rule, "8bit-bottom-left" otherwise."""
    return f"{bits}bit" if tie_rule == TIE_RULE else f"{bits}bit-{tie_rule}"


def golden_path(root: Path, scene_id: str, bits: int, tie_rule: str = TIE_RULE) -> Path:
    """references/<key>/<scene id>.png; a scene id that would lead outside the root is refused (run/ids.py)."""
    return contained(root, Path(golden_key(bits, tie_rule)) / f"{scene_id}.png")


# Golden images decoded once per process, up to this many bytes: a run's worker checks several backends, and each
# compares with the same goldens. Keyed by the file's identity (inode, size, modification time), so a golden
# rewritten on disk is read again; images are read-only.
GOLDEN_MEMO_BYTES = 64 << 20
_decoded = BoundedMemo(GOLDEN_MEMO_BYTES)
_sources = ObjectMemo()  # a decoded golden image -> the memo key (path and identity) of the file it came from


def _read_golden(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    """read_image(path), from the memo while the file is unchanged; FileNotFoundError when it is not a file."""
    try:
        st = os.stat(path)
    except OSError as e:
        if e.errno in (errno.ENOENT, errno.ENOTDIR, errno.EBADF, errno.ELOOP):  # what Path.is_file() calls absent
            raise FileNotFoundError(path) from None
        raise
    if not stat.S_ISREG(st.st_mode):
        raise FileNotFoundError(path)
    key = (str(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
    found = _decoded.get(key)
    if found is None:
        found = read_image(path)
        found[0].flags.writeable = False
        _decoded.put(key, found, found[0].nbytes)
        _sources.put(found[0], (), key)
    return found


def golden_file_bytes(image: np.ndarray) -> bytes | None:
    """The bytes of the golden file `image` was decoded from, while that file is still the one decoded (a run
    copies them instead of encoding the same pixels again); None for any other image."""
    key = _sources.get(image)
    if key is None:
        return None
    try:
        data = Path(key[0]).read_bytes()
        st = os.stat(key[0])
    except OSError:
        return None
    return data if (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns) == key[1:] else None


@dataclass
class GoldenStore:
    root: Path

    def load(self, scene: Scene, bits: int, tie_rule: str = TIE_RULE, content_hash: str | None = None) -> np.ndarray:
        """The golden image of a scene, checked against the scene's current hash (content_hash: scene_hash(scene)
        when the caller has it already)."""
        path = golden_path(self.root, scene.id, bits, tie_rule)
        try:
            image, meta = _read_golden(path)
        except FileNotFoundError:
            raise GoldenError(f"{path}: golden reference missing for {scene.id} ({bits} subpixel bits, {tie_rule}); "
                              f"run: glconform references update --missing") from None
        except ImageFileError as e:
            raise GoldenError(f"{e}; regenerate it with: glconform references update --changed") from None
        want = content_hash or scene_hash(scene)
        got = meta.get("glconform:scene_hash", "")
        if got != want:
            raise GoldenError(f"{path}: stale golden reference for {scene.id}: made for scene hash {got or '(none)'}, "
                              f"the scene now hashes to {want}; run: glconform references update --changed")
        if image.shape[:2] != (scene.height, scene.width):
            raise GoldenError(f"{path}: golden is {image.shape[1]}x{image.shape[0]}, the scene is "
                              f"{scene.width}x{scene.height}; run: glconform references update --changed")
        return image

    def write(self, scene: Scene, bits: int, image: np.ndarray, tie_rule: str = TIE_RULE) -> Path:
        path = golden_path(self.root, scene.id, bits, tie_rule)
        write_image(path, image, {"glconform:scene_id": scene.id, "glconform:scene_hash": scene_hash(scene),
                                  "glconform:generator": f"glconform {__version__}",
                                  "glconform:subpixel_bits": str(bits), "glconform:tie_rule": tie_rule})
        return path

    def status(self, scene: Scene, bits: int, tie_rule: str = TIE_RULE) -> str:
        """'ok', 'missing' or 'changed' (stale, unreadable or no longer what the reference renders)."""
        if not golden_path(self.root, scene.id, bits, tie_rule).is_file():
            return "missing"
        return "ok" if self._holds(scene, bits, tie_rule, render(scene, bits, tie_rule)) else "changed"

    def _holds(self, scene: Scene, bits: int, tie_rule: str, image: np.ndarray) -> bool:
        """Whether a fresh, readable golden equal to `image` is on disk."""
        try:
            return np.array_equal(self.load(scene, bits, tie_rule), image)
        except GoldenError:
            return False

    def update(self, scenes: list[Scene], mode: str = "missing", bits_list=GOLDEN_BITS,
               tie_rules=GOLDEN_TIE_RULES) -> dict[str, int]:
        """Write goldens: `missing` only absent ones, `changed` also stale or differing ones, `all` every one.

        The manifest is read, changed and rewritten under a lock (run/manifest.py), so updates running side by side
        (pytest -n) each add their entries; `all` rebuilds an unreadable manifest instead of refusing it."""
        if mode not in UPDATE_MODES:
            raise ValueError(f"mode {mode!r}; allowed values: {', '.join(UPDATE_MODES)}")
        counts = {"written": 0, "kept": 0}
        entries: dict[str, dict] = {}
        for bits in bits_list:
            for rule in tie_rules:
                key_entries = entries.setdefault(golden_key(bits, rule), {})
                for scene in scenes:
                    path = golden_path(self.root, scene.id, bits, rule)
                    image = None if mode == "missing" and path.is_file() else render(scene, bits, rule)
                    if image is not None and (mode != "changed" or not self._holds(scene, bits, rule, image)):
                        self.write(scene, bits, image, rule)
                        counts["written"] += 1
                    else:
                        counts["kept"] += 1
                    key_entries[scene.id] = {"file": path.relative_to(self.root).as_posix(),
                                             "scene_hash": scene_hash(scene)}
        with lock_manifest(self.root):
            try:
                manifest = self.read_manifest()
            except GoldenError:
                if mode != "all":
                    raise
                manifest = {}
            for key, found in entries.items():
                manifest.setdefault(key, {}).update(found)
            self.write_manifest(manifest)
        return counts

    def read_manifest(self) -> dict:
        """{golden key: {scene id: {"file", "scene_hash"}}}; a GoldenError names the file, the entry and the fix."""
        path = self.root / MANIFEST
        if not path.is_file():
            return {}
        try:
            return parse_manifest(path.read_bytes())
        except ValueError as e:
            raise GoldenError(f"{path}: unreadable manifest: {e}; rebuild it with: "
                              f"glconform references update --all") from None
        except OSError as e:
            raise GoldenError(f"{path}: cannot read the manifest: {e.strerror or e}") from None

    def write_manifest(self, entries: dict) -> None:
        atomic_write_text(self.root / MANIFEST, manifest_text(entries, f"glconform {__version__}"))


def expected_image(scene: Scene, bits: int, store: GoldenStore | None, tie_rule: str = TIE_RULE,
                   reading: Reading = DEFAULT_READING, content_hash: str | None = None) -> np.ndarray:
    """The reference image for a backend snapping to `bits` with `tie_rule` and lighting `reading`: the golden when
    that set exists (goldens hold the default reading), else rendered now. content_hash: scene_hash(scene), when
    the caller has it."""
    if reading_matters(scene.lighting, reading):
        return render(scene, bits, tie_rule, reading)
    if store is not None and bits in GOLDEN_BITS and tie_rule in GOLDEN_TIE_RULES:
        return store.load(scene, bits, tie_rule, content_hash)
    return render(scene, bits, tie_rule)
