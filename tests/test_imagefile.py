"""Image files (glconform.imagefile) against Pillow, an independent PNG codec: what a run, the golden store and an
exec backend's PNG hold is the framebuffer's RGBA exactly, translucent pixels included (PNG stores colour not
multiplied by alpha), with row 0 of an array at the bottom of the picture; a PNG of fewer channels (grey, grey and
alpha, RGB, a palette) reads as the RGBA a viewer shows."""

from __future__ import annotations

import numpy as np
import pytest

from glconform.imagefile import read_image, write_image

Image = pytest.importorskip("PIL.Image", reason="Pillow is a test dependency: pip install -e '.[test]'")


def _every_alpha(seed: int) -> np.ndarray:
    """(32, 16, 4): each alpha value 0-255 twice, under random colours."""
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (32, 16, 4), dtype=np.uint8)
    image[:, :, 3] = rng.permutation(256).astype(np.uint8).reshape(16, 16).repeat(2, axis=0)
    return image


@pytest.mark.parametrize("compression", [None, 1])
def test_written_pixels_are_the_arrays_values_translucent_ones_included(tmp_path, compression):
    image = _every_alpha(1)
    write_image(tmp_path / "a.png", image, compression=compression)
    with Image.open(tmp_path / "a.png") as f:
        assert f.mode == "RGBA" and f.size == (16, 32)
        stored = np.asarray(f)
    assert np.array_equal(stored[::-1], image)  # the file's first row is the array's top row
    back, _ = read_image(tmp_path / "a.png")
    assert np.array_equal(back, image)


def test_read_pixels_are_the_files_values_translucent_ones_included(tmp_path):
    # as an exec backend hands its image over: a PNG written by another program
    image = _every_alpha(2)
    Image.fromarray(np.ascontiguousarray(image[::-1]), "RGBA").save(tmp_path / "b.png")
    back, _ = read_image(tmp_path / "b.png")
    assert back.dtype == np.uint8 and np.array_equal(back, image)


@pytest.mark.parametrize("mode", ["L", "LA", "RGB", "P"])
def test_files_without_four_channels_read_as_their_rgba(tmp_path, mode):
    # grey is each of R, G and B; alpha is the file's, else 255 (what an exec program's PNG shows a viewer)
    rgba = _every_alpha(3)
    if mode in ("L", "LA"):
        rgba[:, :, 1] = rgba[:, :, 2] = rgba[:, :, 0]
    if mode != "LA":
        rgba[:, :, 3] = 255
    picture = Image.fromarray(np.ascontiguousarray(rgba[::-1]), "RGBA")
    picture = picture.convert("P", palette=Image.Palette.ADAPTIVE, colors=256) if mode == "P" else picture.convert(mode)
    picture.save(tmp_path / "c.png")
    with Image.open(tmp_path / "c.png") as f:
        assert f.mode == mode
        want = np.asarray(f.convert("RGBA"))[::-1]  # Pillow's reading of the same file
    back, _ = read_image(tmp_path / "c.png")
    assert np.array_equal(back, want)
    if mode != "P":
        assert np.array_equal(back, rgba)
