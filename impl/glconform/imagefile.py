"""Image files through OpenImageIO. Arrays in glconform have row 0 at the bottom (GL's origin); files are stored
top-down as every viewer expects, so this module is the one place that flips rows."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .atomic import AtomicBatch, atomic_write_with


# A framebuffer's RGBA is what PNG stores (colour not multiplied by alpha). OpenImageIO otherwise takes the pixels it
# writes as premultiplied, divides them by alpha, and multiplies what it reads: a translucent pixel came back changed
UNASSOCIATED_ALPHA = "oiio:UnassociatedAlpha"
FAST_COMPRESSION = 1  # zlib level of the images a run and its report write by the thousand (lossless at any level)


class ImageFileError(ValueError):
    """An image file that cannot be read or written; the message names the file."""


def _oiio():
    try:
        import OpenImageIO as oiio
    except ImportError as e:  # pragma: no cover - a declared dependency
        raise ImageFileError(f"OpenImageIO is not installed ({e}); install: pip install OpenImageIO") from None
    return oiio


def write_image(path: str | Path, image: np.ndarray, metadata: dict[str, str] | None = None,
                batch: AtomicBatch | None = None, compression: int | None = None) -> None:
    """Write a (H, W, C) uint8 array with lower-left origin as a lossless PNG; metadata become PNG text chunks.
    With a batch, the file is in place (and durable) when the batch commits. compression: the zlib level (0-9;
    OpenImageIO's default when None); a lower level trades bytes for time, never pixels."""
    oiio = _oiio()
    path = Path(path)
    image = np.ascontiguousarray(image[::-1])
    if image.ndim == 2:
        image = image[:, :, None]
    h, w, c = image.shape
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    spec.attribute(UNASSOCIATED_ALPHA, 1)
    for key, value in (metadata or {}).items():
        spec.attribute(key, str(value))
    if compression is not None:
        spec.attribute("png:compressionLevel", int(compression))
    # written under a temporary name and renamed (glconform.atomic), so a reader (or a second writer of the same
    # file) never sees half, and a full disk never leaves an empty or truncated PNG in place
    write = (batch.write_with if batch is not None else atomic_write_with)
    write(path, lambda tmp: _write_png(oiio, path, tmp, spec, image))


_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _write_png(oiio, path: Path, tmp: Path, spec, image: np.ndarray) -> None:
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(tmp), spec):
        raise OSError(f"{path}: cannot write image: {oiio.geterror().strip() or 'cannot open the file'}")
    written = out.write_image(image)
    error = out.geterror().strip()
    closed = out.close()  # the last bytes reach the file here: a full disk shows up as a failed close
    error = error or out.geterror().strip() or oiio.geterror().strip()
    if not (written and closed):
        raise OSError(f"{path}: cannot write image: {error or 'write failed'}")
    with open(tmp, "rb") as f:  # a PNG cut short by a full disk lacks its final IEND chunk
        f.seek(max(0, os.path.getsize(tmp) - len(_PNG_END)))
        if f.read() != _PNG_END:
            raise OSError(f"{path}: cannot write image: the file came out truncated (disk full?)")


def read_image(path: str | Path, channels: int | None = 4) -> tuple[np.ndarray, dict[str, str]]:
    """Read an image as uint8 with lower-left origin, and its text metadata."""
    oiio = _oiio()
    path = Path(path)
    if not path.is_file():
        raise ImageFileError(f"{path}: no such image file")
    config = oiio.ImageSpec()
    config.attribute(UNASSOCIATED_ALPHA, 1)
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise ImageFileError(f"{path}: not a readable image ({oiio.geterror().strip() or 'unknown format'})")
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.UINT8)
        if pixels is None or getattr(pixels, "size", 0) == 0:
            raise ImageFileError(f"{path}: corrupt or truncated image ({inp.geterror().strip()})")
        metadata = {a.name: str(a.value) for a in spec.extra_attribs}
    finally:
        inp.close()
    image = np.asarray(pixels, dtype=np.uint8).reshape(spec.height, spec.width, spec.nchannels)[::-1]
    if channels == 4 and image.shape[2] != 4:
        image = _as_rgba(image)
    return np.ascontiguousarray(image), metadata


def _as_rgba(image: np.ndarray) -> np.ndarray:
    """(H, W, 4) of an image of 1 (grey), 2 (grey, alpha), 3 (RGB) or more (RGBA first) channels: grey is each
    of R, G and B, and alpha is 255 where the file has none."""
    c = image.shape[2]
    if c > 4:
        return image[:, :, :4]
    rgba = np.full(image.shape[:2] + (4,), 255, np.uint8)
    rgba[:, :, :3] = image[:, :, :3] if c >= 3 else image[:, :, :1]
    if c == 2:
        rgba[:, :, 3] = image[:, :, 1]
    return rgba
