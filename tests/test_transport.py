"""The worker's transport: a scene's vertex attributes reach the renderer as float64 arrays holding exactly the
Scene's numbers (made once per Draw and shared), and images of every size come back whole through the shared block
(which grows as needed), whether the renderer returns an image or draws into the block."""

from __future__ import annotations

import gc
import struct

import numpy as np
import pytest

from glconform.backends.packed import ATTRIBUTES, PackedDraw, draw_arrays, pack_draws, write_payload
from glconform.scene.arrays import vertex_array
from glconform.backends.worker import WorkerBackend, WorkerSpec, pack_scene, unpack_scene
from glconform.scene import Draw, Scene
from glconform.scene.fields import replace_checked_fields
from glconform.scene.features import FEATURES
from glconform.scene.matrices import pixel_ortho


def _scene(width=8, height=6):
    return Scene(id="transport", width=width, height=height, projection=pixel_ortho(width, height), draws=(
        Draw("triangles", ((1, 1, 0, 1), (7.1, 1e-300, 0.1, 1), (4, 5, -0.0, 1)),
             colors=((0.1, 0.2, 0.3, 1.0), (1.0, 0.5, 1 / 3, 0.25), (0.0, 0.0, 0.0, 1.0)),
             normals=((0.0, 0.0, 1.0), (1e-17, 2.0, 3.0), (-1.0, 0.0, 0.0))),
        Draw("lines", ((0.5, 0.5), (6.25, 4.75)))))


def _doubles(values) -> bytes:
    """The tuples' numbers as little-endian IEEE doubles, by struct (independent of numpy's conversion)."""
    flat = [x for vertex in values for x in vertex]
    return struct.pack(f"<{len(flat)}d", *flat)


def test_packed_scene_holds_the_scene_numbers_exactly():
    scene = _scene()
    bare, layout, arrays, size = pack_scene(scene)
    assert size == sum(a.nbytes for a in arrays) == 8 * (3 * 4 + 3 * 4 + 3 * 3 + 2 * 4)
    block = bytearray(16 + size)
    write_payload(arrays, block, 16)
    got = unpack_scene(bare, layout, memoryview(block), 16)
    assert replace_checked_fields(got, draws=()) == replace_checked_fields(scene, draws=())
    for mine, theirs in zip(got.draws, scene.draws):
        assert mine.mode == theirs.mode and mine.is_line == theirs.is_line
        for name, _ in ATTRIBUTES:
            want = getattr(theirs, name)
            if want is None:
                assert getattr(mine, name) is None
            else:  # bit for bit, -0.0 and denormal-range values included
                assert getattr(mine, name).dtype == np.float64
                assert getattr(mine, name).tobytes() == _doubles(want)


def test_layout_is_draw_after_draw_positions_colors_normals_without_gaps():
    layout, _, size = pack_draws(_scene().draws)
    # triangles: 3 positions (96 bytes) at 0, 3 colours at 96, 3 normals (72 bytes) at 192; the line's 2 positions
    # at 264, no colours or normals.
    assert layout == [("triangles", 3, [(0, 4), (96, 4), (192, 3)]), ("lines", 2, [(264, 4), None, None])]
    assert size == 264 + 64


def test_unpacked_arrays_are_read_only_views_of_the_buffer():
    scene = _scene()
    bare, layout, arrays, size = pack_scene(scene)
    block = bytearray(size)
    write_payload(arrays, block)
    got = unpack_scene(bare, layout, memoryview(block))
    positions = got.draws[0].positions
    assert not positions.flags.writeable
    block[0:8] = struct.pack("<d", 42.0)  # a view, not a copy: the renderer reads the block itself
    assert positions[0, 0] == 42.0


def test_a_draws_arrays_are_made_once_shared_read_only_and_dropped_with_it():
    draw = Draw("lines", ((0.5, 0.5), (6.25, 4.75)), ((1, 0, 0, 1), (0, 1, 0, 1)))
    first = draw_arrays(draw)
    assert draw_arrays(draw)[0] is first[0] and first[2] is None
    assert first[0].tolist() == [[0.5, 0.5, 0.0, 1.0], [6.25, 4.75, 0.0, 1.0]]
    with pytest.raises(ValueError, match="read-only"):
        first[1][0, 0] = 2.0
    import glconform.scene.arrays as arrays
    key = id(draw)
    assert key in arrays._ARRAYS
    del draw, first
    gc.collect()
    assert key not in arrays._ARRAYS  # the cache does not keep dead scenes' vertices
    packed_draw = PackedDraw("lines", np.zeros((2, 4)))
    assert draw_arrays(packed_draw)[0] is packed_draw.positions


def test_vertex_array_falls_back_for_ragged_input():
    assert vertex_array(((1, 2, 3, 4), (5, 6, 7, 8)), 4).tolist() == [[1, 2, 3, 4], [5, 6, 7, 8]]
    assert vertex_array(np.ones((2, 3), np.float32), 3).dtype == np.float64


class EchoRenderer:
    """Draws, per pixel, bytes computed from the packed arrays it received: what came through is what is drawn."""

    def info(self):
        return {"vendor": "glconform tests", "renderer": "echo", "version": "1.0", "subpixel_bits": 8,
                "features": sorted(FEATURES), "notes": ""}

    def render(self, scene):
        total = sum(float(d.positions.sum()) + (0.0 if d.colors is None else float(d.colors.sum()))
                    for d in scene.draws)
        image = np.empty((scene.height, scene.width, 4), np.uint8)
        image[..., 0] = np.arange(scene.width, dtype=np.uint8)[None, :]
        image[..., 1] = np.arange(scene.height, dtype=np.uint8)[:, None]
        image[..., 2] = int(total * 16) % 256
        image[..., 3] = 255
        return image


class EchoIntoRenderer(EchoRenderer):
    """The same image, drawn into the worker's block (render's `out`), as the GL renderers do."""

    def render(self, scene, out=None):
        out[...] = super().render(scene)
        return out


@pytest.mark.parametrize("renderer", [EchoRenderer, EchoIntoRenderer])
def test_images_of_growing_and_shrinking_size_come_back_whole_and_stay_so_while_held(renderer):
    backend = WorkerBackend(WorkerSpec(name="echo", renderer=f"{__name__}:{renderer.__name__}", scene_timeout=30))
    sizes = ((8, 6), (300, 200), (5, 3), (640, 480), (7, 7), (300, 201), (2, 2))  # more than LENT_BLOCKS_MAX
    try:
        held = []
        for width, height in sizes:
            scene = _scene(width, height)
            image = backend.render(scene)
            want = EchoRenderer().render(_through_bytes(scene))
            assert image.shape == (height, width, 4) and np.array_equal(image, want)
            held.append((image, want))
        # every image is still what was drawn: a block lent with an image is never drawn into again while it lives
        assert all(np.array_equal(image, want) for image, want in held)
        assert backend.restarts == 0
    finally:
        backend.close()
    assert all(np.array_equal(image, want) for image, want in held)  # closing the backend leaves them readable


def test_an_image_is_a_view_of_its_block_which_the_next_render_reuses_once_the_image_is_gone():
    backend = WorkerBackend(WorkerSpec(name="echo", renderer=f"{__name__}:EchoIntoRenderer", scene_timeout=30))
    scene = _scene(64, 32)
    want = EchoRenderer().render(_through_bytes(scene))
    try:
        for _ in range(6):
            image = backend.render(scene)
            assert not image.flags.owndata and np.array_equal(image, want)  # the pixels were not copied
            del image
        assert backend._blocks.made == 1  # the block came back with each image and was drawn into again
        kept = backend.render(scene)[::2, 1:]  # a view of the image keeps the image's block lent
        other = backend.render(scene.replace(draws=(Draw("lines", ((0.5, 0.5), (60.0, 30.0))),)))
        assert np.array_equal(kept, want[::2, 1:]) and not np.array_equal(other, want)
        assert backend._blocks.made == 2
        backend.close()
        assert np.array_equal(kept, want[::2, 1:])  # an image lent before close() is still whole
        for _ in range(3):  # a render after close() starts a new worker, with blocks of its own
            again = backend.render(scene)
            assert not again.flags.owndata and np.array_equal(again, want)
            del again
        assert backend._blocks.made == 1 and backend.restarts == 1
    finally:
        backend.close()


def _through_bytes(scene):
    bare, layout, arrays, size = pack_scene(scene)
    block = bytearray(size)
    write_payload(arrays, block)
    return unpack_scene(bare, layout, memoryview(block))


def test_float32_from_the_shared_arrays_is_the_float32_of_the_tuples():
    """GL renderers now narrow the shared float64 arrays instead of the tuples: the same IEEE rounding, so the
    same vertices reach the driver. Halfway cases between two floats (ties to even) included."""
    rng = np.random.default_rng(3)
    halfway = [float(np.float32(1.0)) + 2.0 ** -24, float(np.float32(3.0)) + 3 * 2.0 ** -23, -(1 + 2.0 ** -24)]
    values = rng.normal(0, 1e3, 4000).tolist() + halfway + [1e-46, -0.0, 3.4028235e38]
    values += [0.0] * (-len(values) % 4)
    tuples = tuple(tuple(values[i:i + 4]) for i in range(0, len(values), 4))
    direct = np.array([struct.unpack("<f", struct.pack("<f", v))[0] for v in values], np.float32)  # struct rounds
    narrowed = draw_arrays(Draw("lines", tuples))[0].astype(np.float32)
    assert narrowed.reshape(-1).tobytes() == direct.tobytes()
