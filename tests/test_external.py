"""The exec adapter (process protocols 1 to 4): the C example rasterizer against hand-computed images, and programs that
misbehave in every way the protocol names, each of which must become a BackendError quoting its stderr while the
next scene still renders."""

from __future__ import annotations

import json
import mmap
import os
import shlex
import shutil
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from glconform.backends.base import BackendError, BackendInfo, BackendUnavailable, Unsupported
from glconform.backends.external import (SHARED_MEMORY_FD, ExecBackend, binary_request, decode_image,
                                         scene_request)
from glconform.backends.plugins import load_backend
from glconform.compare.verdict import ERROR, FAIL, PASS, PASS_ALLOWED, SKIP
from glconform.run import run_suite
from glconform.scene import Draw, Scene, scene_from_dict, scene_to_dict
from glconform.scene.matrices import ortho, pixel_ortho, translate

ROOT = Path(__file__).resolve().parent.parent
C_EXAMPLE = ROOT / "examples" / "c-rasterizer"
CC_HINT = "install a C compiler and make: apt-get install gcc make"


# ------------------------------------------------------------------------------------------------ the C example

@pytest.fixture(scope="module")
def softrast(tmp_path_factory) -> Path:
    """examples/c-rasterizer built with cc, exactly as its README's direct command does."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip(f"no C compiler on PATH; {CC_HINT}")
    out = tmp_path_factory.mktemp("softrast") / "softrast"
    build = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(out),
                            str(C_EXAMPLE / "src" / "softrast.c"), str(C_EXAMPLE / "src" / "json.c"), "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    return out


def test_makefile_builds_the_example(tmp_path):
    make = shutil.which("make")
    if make is None or not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip(f"make or cc missing; {CC_HINT}")
    build = subprocess.run([make, "-C", str(C_EXAMPLE), f"BUILD={tmp_path}"], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    describe = subprocess.run([str(tmp_path / "softrast"), "--describe"], capture_output=True, text=True)
    assert '"name": "softrast"' in describe.stdout


@pytest.fixture(params=["serve", "serve-pipes", "one-shot"])
def c_backend(request, softrast):
    """The C example as a server with shared memory (protocol 4), a server with pipes alone, one process a scene."""
    if request.param == "serve-pipes":
        backend = ExecBackend([str(softrast)], shared_memory=False)
    else:
        backend = load_backend(f"exec:{shlex.quote(str(softrast))}{'' if request.param == 'serve' else ' --no-serve'}")
    assert backend.serve == request.param.startswith("serve")
    assert backend.shared_memory == (request.param == "serve") == ("shared memory" in backend.describe().notes)
    yield backend
    backend.close()


def scene_of(*draws: Draw, size=(8, 8), **kw) -> Scene:
    w, h = size
    kw.setdefault("projection", pixel_ortho(w, h))
    return Scene(id=kw.pop("id", "test/adapter"), width=w, height=h, draws=draws, **kw)


def covered(image: np.ndarray, clear=(0, 0, 0)) -> set[tuple[int, int]]:
    """(x, y) window coordinates of the pixels whose colour is not the clear colour."""
    ys, xs = np.nonzero(np.any(image[:, :, :3] != clear, axis=2))
    return set(zip(xs.tolist(), ys.tolist()))


GREEN = (0.0, 1.0, 0.0, 1.0)
RED = (1.0, 0.0, 0.0, 1.0)


def test_describe(c_backend):
    info = c_backend.describe()
    assert (info.name, info.kind, info.subpixel_bits) == ("softrast", "exec", 4)
    # protocol 1: "lines" also covers line loops, which that version had no name for
    assert info.features == {"lines", "line_loops", "triangles", "flat_shading", "additive_blend"}
    assert ("mode: serve" in info.notes) == c_backend.serve


def test_bresenham_line_draws_both_endpoints(c_backend):
    # Window (1.5, 1.5) -> (6.5, 3.5): the pixels holding the endpoints are (1, 1) and (6, 3); dx = 5, dy = 2.
    # Bresenham picks y = round(x * 2/5) (0.4, 0.8, 1.2, 1.6 -> 0, 1, 1, 2) and draws both ends: 6 fragments.
    # Diamond-exit would stop before (6, 3), whose diamond holds the last endpoint.
    image = c_backend.render(scene_of(Draw("lines", ((1.5, 1.5), (6.5, 3.5)), (GREEN, GREEN))))
    assert covered(image) == {(1, 1), (2, 1), (3, 2), (4, 2), (5, 3), (6, 3)}
    assert image[1, 1].tolist() == [0, 255, 0, 255]


def test_horizontal_line_and_strip_joint(c_backend):
    # A strip (1.5,1.5) -> (4.5,1.5) -> (4.5,4.5) with additive blending: both segments draw the shared pixel (4, 1).
    quarter = (0.25, 0.25, 0.25, 0.25)
    image = c_backend.render(scene_of(Draw("line_strip", ((1.5, 1.5), (4.5, 1.5), (4.5, 4.5)), (quarter,) * 3),
                                      blend="additive", clear_color=(0, 0, 0, 0)))
    assert covered(image) == {(1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (4, 4)}
    assert image[1, 4, 0] == 128 and image[1, 1, 0] == 64 and image[4, 4, 0] == 64  # round(0.25 * 255) = 64


def test_triangle_inclusive_edges_through_matrices(c_backend):
    # Object (0,0),(3,0),(0,3) moved by (0.5, 0.5) and projected by ortho(0,4,0,4) onto 8x8 pixels: window
    # (1,1),(7,1),(1,7). Centres (i+.5, j+.5) with i, j >= 1 and i+j+1 <= 8; ">= 0" keeps the hypotenuse centres.
    scene = scene_of(Draw("triangles", ((0, 0), (3, 0), (0, 3)), (RED,) * 3),
                     projection=ortho(0, 4, 0, 4), modelview=translate(0.5, 0.5, 0))
    expected = {(i, j) for i in range(1, 8) for j in range(1, 8) if i + j <= 7}
    assert len(expected) == 21
    assert covered(c_backend.render(scene)) == expected


def test_shared_edge_is_drawn_twice(c_backend):
    # Two triangles share the diagonal (1,1)-(7,7); additive blending counts the hits. Centres on the diagonal
    # (i+.5, i+.5), i = 1..6, are on the shared edge: an inclusive test draws them twice (a double hit).
    c = (0.25, 0.0, 0.0, 0.25)
    scene = scene_of(Draw("triangles", ((1, 1), (7, 1), (7, 7), (1, 1), (7, 7), (1, 7)), (c,) * 6),
                     blend="additive", clear_color=(0, 0, 0, 0))
    image = c_backend.render(scene)
    red = image[:, :, 0]
    assert {(x, y) for y, x in zip(*np.nonzero(red == 128))} == {(i, i) for i in range(1, 7)}
    assert np.count_nonzero(red == 64) == 36 - 6
    assert np.count_nonzero(red) == 36


def test_smooth_and_flat_colour(c_backend):
    # Smooth: window-space barycentrics of (0,0),(8,0),(0,8) at centre (4.5, 2.5) are (0.125, 0.5625, 0.3125).
    tri = Draw("triangles", ((0, 0), (8, 0), (0, 8)), ((1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1)))
    pixel = c_backend.render(scene_of(tri))[2, 4].astype(int)
    assert np.abs(pixel - (32, 143, 80, 255)).max() <= 1  # 0.125*255 = 31.9, 0.5625*255 = 143.4, 0.3125*255 = 79.7
    # Flat: a strip's triangle i takes the colour of vertex i+2.
    colors = ((1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1), (1, 1, 0, 1))
    strip = Draw("triangle_strip", ((1, 1), (7, 1), (1, 7), (7, 7)), colors)
    image = c_backend.render(scene_of(strip, shade_model="flat"))
    assert image[2, 2].tolist() == [0, 0, 255, 255]    # lower-left triangle (v0, v1, v2)
    assert image[5, 5].tolist() == [255, 255, 0, 255]  # upper-right triangle (v2, v1, v3)


def test_serve_and_one_shot_agree(softrast):
    scenes = [scene_of(Draw("triangle_fan", ((4, 4), (7, 1), (7, 7), (1, 7)), ((1, 0.5, 0.25, 1),) * 4), id="a"),
              scene_of(Draw("line_loop", ((1.5, 1.5), (6.5, 2.5), (3.5, 6.5)), (GREEN,) * 3), id="b")]
    with ExecBackend([str(softrast)], serve=True) as served, ExecBackend([str(softrast)], serve=False) as once:
        for scene in scenes:
            assert np.array_equal(served.render(scene), once.render(scene))


def test_c_program_rejects_bad_json(softrast):
    result = subprocess.run([str(softrast)], input=b'{"width": 8, "height": [', capture_output=True)
    assert result.returncode == 1
    assert b"not valid JSON" in result.stderr
    result = subprocess.run([str(softrast)], input=b'{"width": 0, "height": 4, "draws": []}', capture_output=True)
    assert result.returncode == 1 and b"width" in result.stderr
    # In serve mode a bad request gets a GLCE error reply and the server keeps serving.
    good = scene_request(scene_of(Draw("lines", ((1.5, 1.5), (3.5, 1.5)), (GREEN, GREEN)), size=(4, 2)))
    result = subprocess.run([str(softrast), "--serve"], input=b"[1, 2\n" + good, capture_output=True)
    out = result.stdout
    first = int.from_bytes(out[:8], "little")
    assert out[8:12] == b"GLCE" and b"not valid JSON" in out[12:8 + first]
    rest = out[8 + first:]
    assert int.from_bytes(rest[:8], "little") == 16 + 4 * 2 * 4 and rest[8:12] == b"GLCR"


# ------------------------------------------------------------------------------------------------ misbehaviour

MISBEHAVING = textwrap.dedent(r'''
    """A protocol-v1 program that misbehaves as the scene id's first component says."""
    import json, os, signal, struct, sys, time, zlib

    def raw(scene, width=None, height=None):
        w = scene["width"] if width is None else width
        h = scene["height"] if height is None else height
        pixel = bytes(round(v * 255) for v in scene["clear_color"])
        return struct.pack("<4sIII", b"GLCR", 1, w, h) + pixel * (w * h)

    def png(scene):
        # Top-down rows as PNG stores them: row 0 of the file is the top row; the bottom row is made red.
        w, h = scene["width"], scene["height"]
        rows = [b"\0" + (b"\x00\x00\xff\xff" if y < h - 1 else b"\xff\x00\x00\xff") * w for y in range(h)]
        chunk = lambda kind, data: (struct.pack(">I", len(data)) + kind + data
                                    + struct.pack(">I", zlib.crc32(kind + data)))
        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))

    def reply(scene, serving):
        how = scene["id"].split("/")[0]
        sys.stderr.write(f"misbehave: {how}\n")
        sys.stderr.flush()
        if how == "sleep":
            time.sleep(60)
        if how == "exit1":
            sys.exit(1)
        if how == "crash":
            os.kill(os.getpid(), signal.SIGSEGV)
        if how == "garbage":
            return b"this is not an image at all\n" * 3, "unframed" if serving else None
        if how == "half":
            full = raw(scene)
            return full[: len(full) // 2], len(full)  # serving: announce the whole, send half, die
        if how == "wrongsize":
            return raw(scene, width=scene["width"] + 1), None
        if how == "png":
            return png(scene), None
        if how == "halfpng":
            data = png(scene)
            return data[: len(data) - 20], None
        if how == "error":
            return b"GLCEno such feature: teapots", None
        return raw(scene), None

    args = sys.argv[1:]
    if "--describe" in args:
        print(json.dumps({"protocol": 1, "name": "misbehaving", "serve": "serve" in args}))
    elif "--serve" in args:
        for line in sys.stdin.buffer:
            data, announced = reply(json.loads(line), True)
            if announced != "unframed":
                sys.stdout.buffer.write(struct.pack("<Q", len(data) if announced is None else announced))
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
            if isinstance(announced, int):
                sys.exit(3)
    else:
        data, _ = reply(json.load(sys.stdin), False)
        sys.stdout.buffer.write(data)
''')

TIMEOUT = 1.5  # seconds; the "sleep" program sleeps 60


@pytest.fixture(scope="module")
def misbehaving_script(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("misbehaving") / "misbehaving.py"
    path.write_text(MISBEHAVING)
    return path


@pytest.fixture(params=["serve", "one-shot"])
def misbehaving(request, misbehaving_script):
    argv = [sys.executable, str(misbehaving_script)] + (["serve"] if request.param == "serve" else [])
    backend = ExecBackend(argv, timeout=TIMEOUT)
    assert backend.serve == (request.param == "serve")
    yield backend
    backend.close()


def tiny(how: str, n: int = 0) -> Scene:
    """A 3x2 scene whose only line lies below the viewport: the correct image is the clear colour."""
    return scene_of(Draw("lines", ((0.5, -5.5, 0, 1), (2.5, -5.5, 0, 1))), size=(3, 2),
                    id=f"{how}/case" + (str(n) if n else ""), clear_color=(0.2, 0.4, 0.6, 1.0))


CLEAR = [51, 102, 153, 255]  # round((0.2, 0.4, 0.6, 1) * 255)

CASES = {
    "sleep": (r"timed out after 1\.5 s", r"timed out after 1\.5 s"),
    "exit1": (r"exited with status 1", r"closed its stdout after 0 reply bytes; it exited with status 1"),
    "crash": (r"killed by signal 11 \(SIGSEGV\)", r"killed by signal 11 \(SIGSEGV\)"),
    "garbage": (r"not an image: output starts with b'this is not", r"not a length-prefixed reply"),
    "half": (r"truncated GLCR image: 4 of 24 pixel bytes",
             r"closed its stdout after 28 of 48 reply bytes; it exited with status 3"),
    "wrongsize": (r"image of 4x2; the scene is 3x2", r"image of 4x2; the scene is 3x2"),
    "halfpng": (r"truncated PNG", r"truncated PNG"),
    "error": (r"reported an error: no such feature: teapots", r"reported an error: no such feature: teapots"),
}


@pytest.mark.parametrize("how", sorted(CASES))
def test_misbehaviour_is_an_error_and_the_next_scene_renders(misbehaving, how):
    one_shot, served = CASES[how]
    with pytest.raises(BackendError, match=served if misbehaving.serve else one_shot) as caught:
        misbehaving.render(tiny(how))
    message = str(caught.value)
    assert f"{how}/case" in message                # names the scene
    assert f"misbehave: {how}" in message          # and quotes the program's stderr
    image = misbehaving.render(tiny("ok"))         # the run goes on (a dead server is restarted)
    assert image.shape == (2, 3, 4) and (image == CLEAR).all()


def test_png_output_is_read_with_gl_row_order(misbehaving):
    image = misbehaving.render(tiny("png"))
    assert image[0].tolist() == [[255, 0, 0, 255]] * 3  # the PNG's last (bottom) row is row 0 here
    assert image[1].tolist() == [[0, 0, 255, 255]] * 3


def test_server_serves_many_scenes_in_one_process(misbehaving_script):
    with ExecBackend([sys.executable, str(misbehaving_script), "serve"], timeout=5) as backend:
        backend.render(tiny("ok"))
        pid = backend._server.proc.pid
        for _ in range(5):
            backend.render(tiny("ok"))
        assert backend._server.proc.pid == pid


def test_decode_rejects_trailing_bytes_and_unknown_versions():
    scene = tiny("ok")
    good = b"GLCR" + (1).to_bytes(4, "little") + (3).to_bytes(4, "little") + (2).to_bytes(4, "little") + bytes(24)
    assert decode_image(good, scene, "p").shape == (2, 3, 4)
    with pytest.raises(BackendError, match="2 bytes after the GLCR image"):
        decode_image(good + b"xx", scene, "p")
    with pytest.raises(BackendError, match="GLCR image version 2"):
        decode_image(b"GLCR" + (2).to_bytes(4, "little") + good[8:], scene, "p")
    with pytest.raises(BackendError, match="wrote no image"):
        decode_image(b"", scene, "p")


# ------------------------------------------------------------------------------------------------ describe

def describe_program(tmp_path: Path, body: str) -> list[str]:
    path = tmp_path / "describe.py"
    path.write_text(textwrap.dedent(body))
    return [sys.executable, str(path)]


@pytest.mark.parametrize("output, reason", [
    ('print("hello")', "printed no JSON object"),
    ('print(\'{"protocol": 5}\')', "protocol 5; this glconform speaks protocol 1, 2, 3 or 4"),
    ('print(\'{"protocol": 3, "shared_memory": true}\')', "unknown field.s. shared_memory for protocol 3"),
    ('print(\'{"protocol": 4, "shared_memory": 1}\')', "field shared_memory must be true or false, got 1"),
    ('print(\'{"protocol": 1, "alpha_bits": 8}\')', "unknown field.s. alpha_bits for protocol 1"),
    ('print(\'{"protocol": 2, "subpixel_bits": 17}\')', 'subpixel_bits must be an integer 0 to 16 or "float"'),
    ('print(\'{"protocol": 1, "subpixel_bits": "float"}\')', "subpixel_bits must be an integer 0 to 24"),
    ('print(\'{"protocol": 2, "alpha_bits": -1}\')', "alpha_bits must be an integer 0 to 16"),
    ('print(\'{"features": ["lines", "teapots"]}\')', "unknown feature.s. teapots; allowed: lines"),
    ('print(\'{"subpixel_bits": "eight"}\')', "subpixel_bits must be an integer 0 to 24"),
    ('print(\'{"colour": "blue"}\')', "unknown field.s. colour for protocol 1; allowed: protocol, name"),
    ('import time; time.sleep(60)', "did not finish within 1 s"),
])
def test_bad_describe_makes_the_backend_unavailable(tmp_path, output, reason):
    with pytest.raises(BackendUnavailable, match=reason):
        ExecBackend(describe_program(tmp_path, output), describe_timeout=1)


def test_program_without_describe_gets_defaults(tmp_path):
    argv = describe_program(tmp_path, """
        import sys
        if "--describe" in sys.argv:
            sys.exit("unknown option --describe")
    """)
    backend = ExecBackend(argv)
    info = backend.describe()
    assert info.name == Path(sys.executable).name and backend.serve is False  # the program's file name
    assert "--describe exited with status 1; defaults used" in info.notes
    assert {"lines", "triangles", "lighting"} <= info.features  # tried on everything


def test_exec_spec_errors(tmp_path):
    with pytest.raises(BackendUnavailable, match="no such program 'no/such/rasterizer'"):
        load_backend("exec:no/such/rasterizer --fast")
    with pytest.raises(BackendUnavailable, match="is not on PATH"):
        load_backend("exec:glconform-no-such-program-anywhere")
    with pytest.raises(BackendUnavailable, match="no program"):
        load_backend("exec:  ")
    with pytest.raises(BackendUnavailable, match="quotation"):
        load_backend("exec:prog 'unclosed")
    script = tmp_path / "not-executable"
    script.write_text("#!/bin/sh\n")
    with pytest.raises(BackendUnavailable, match="not executable"):
        load_backend(f"exec:{script}")


def test_arguments_reach_the_program_unsplit_by_any_shell(tmp_path, misbehaving_script):
    # A spaced argument quoted in the spec stays one argument; shell syntax is not interpreted.
    argv_dump = tmp_path / "argv.py"
    argv_dump.write_text(textwrap.dedent("""
        import json, sys
        print(json.dumps({"protocol": 1, "name": json.dumps(sys.argv[1:])}))
    """))
    backend = load_backend(f"exec:{shlex.quote(sys.executable)} {shlex.quote(str(argv_dump))} 'a b' '$HOME;' '|x'")
    assert backend.name == '["a b", "$HOME;", "|x", "--describe"]'


# ------------------------------------------------------------------------------------------------ verdicts

def canonical(scene: Scene) -> Scene:
    """Vectors at full size, as scene files and families give them to the reference."""
    return scene_from_dict(scene_to_dict(scene))


def test_run_gives_error_verdicts_with_reasons_and_goes_on(tmp_path, misbehaving_script):
    hows = ["crash", "ok", "exit1", "ok", "garbage", "ok", "half", "wrongsize", "ok"]
    scenes = [canonical(tiny(how, i + 1)) for i, how in enumerate(hows)]
    spec = f"exec:{shlex.quote(sys.executable)} {shlex.quote(str(misbehaving_script))} serve"
    summary = run_suite(scenes, [spec], tmp_path / "run")
    verdicts = [(r.scene_id.split("/")[0], r.verdict) for r in summary.results]
    assert verdicts == [(how, PASS if how == "ok" else ERROR) for how in hows]
    reasons = {r.scene_id.split("/")[0]: r.message for r in summary.results if r.verdict == ERROR}
    assert "SIGSEGV" in reasons["crash"] and "exited with status 1" in reasons["exit1"]
    assert "not a length-prefixed reply" in reasons["garbage"] and "closed its stdout" in reasons["half"]
    assert "image of 4x2; the scene is 3x2" in reasons["wrongsize"]
    assert all(f"misbehave: {how}" in reasons[how] for how in reasons)  # stderr reaches the verdict


def joint_scenes() -> dict[str, Scene]:
    quarter = (0.25, 0.25, 0.25, 0.25)
    red = (0.25, 0.0, 0.0, 0.25)
    return {s.id: canonical(s) for s in (
        scene_of(Draw("lines", ((1.5, 1.5), (6.5, 3.5)), (GREEN, GREEN)), id="adapter/line"),
        # two x-major, left-to-right segments sharing (4.5, 1.5): GL 4.6 14.5.1 rule 4 forbids a duplicate there
        scene_of(Draw("line_strip", ((1.5, 1.5), (4.5, 1.5), (7.5, 2.5)), (quarter,) * 3), id="adapter/strip",
                 blend="additive", clear_color=(0, 0, 0, 0)),
        scene_of(Draw("triangles", ((1, 1), (7, 1), (7, 7), (1, 1), (7, 7), (1, 7)), (red,) * 6),
                 id="adapter/square", blend="additive", watertight=True, clear_color=(0, 0, 0, 0)))}


def findings_of(result) -> dict[tuple[str, str], set[tuple[int, int]]]:
    return {(f["category"], f["rule"]): {tuple(p) for p in f["pixels"]} for f in result.findings}


def test_c_example_differences_are_named(tmp_path, softrast):
    summary = run_suite(list(joint_scenes().values()), [f"exec:{shlex.quote(str(softrast))}"], tmp_path / "run")
    r = {res.scene_id.split("/")[1]: res for res in summary.results}
    # Bresenham draws the last endpoint's pixel (6, 3): one fragment more than diamond-exit, allowed by rule 2.
    assert r["line"].verdict == PASS_ALLOWED and r["line"].counts == {"diamond-exit: allowed": 1}
    assert findings_of(r["line"])[("diamond-exit: allowed", "rule 2")] == {(6, 3)}
    # Both segments draw the shared endpoint's pixel (4, 1): a duplicate fragment, rule 4 broken.
    assert r["strip"].verdict == FAIL
    assert (4, 1) in findings_of(r["strip"])[("diamond-exit: violation", "rule 4")]
    # The inclusive edge test draws the diagonal centres (i+.5, i+.5), i = 1..6, in both triangles.
    assert r["square"].verdict == FAIL and r["square"].counts == {"double hit": 6}
    assert findings_of(r["square"])[("double hit", "double hit")] == {(i, i) for i in range(1, 7)}


def test_pillow_differences_are_named(tmp_path):
    pytest.importorskip("PIL", reason="Pillow is not installed; pip install Pillow")
    scenes = joint_scenes()
    line = canonical(scene_of(Draw("lines", ((1.5, 2.5), (5.5, 2.5)), (GREEN, GREEN)), id="adapter/hline"))
    c = (0.25, 0.0, 0.0, 0.25)
    square = canonical(scene_of(Draw("triangles", ((1.5, 1.5), (7.5, 1.5), (7.5, 7.5), (1.5, 1.5), (7.5, 7.5),
                                                   (1.5, 7.5)), (c,) * 6), size=(9, 9), id="adapter/centres",
                                blend="additive", watertight=True, clear_color=(0, 0, 0, 0)))
    summary = run_suite([line, scenes["adapter/strip"], square], ["glconform.contrib.pillow_backend:PillowBackend"],
                        tmp_path / "run")
    r = {res.scene_id.split("/")[1]: res for res in summary.results}
    # ImageDraw.line draws both endpoints: (5, 2) is one fragment more than diamond-exit (rule 2, allowed) ...
    assert r["hline"].verdict == PASS_ALLOWED
    assert findings_of(r["hline"])[("diamond-exit: allowed", "rule 2")] == {(5, 2)}
    # ... and where a strip's segments meet it draws the shared pixel twice (rule 4).
    assert (4, 1) in findings_of(r["strip"])[("diamond-exit: violation", "rule 4")]
    # Closed polygons with corners on pixel centres: the 7 diagonal centres are drawn by both triangles (double
    # hit); the bottom row (2..7, 1) and right column (7, 2..6) are drawn although the reference's top-left rule
    # gives those edge centres to no triangle of this mesh (edge ownership, still watertight): 6 + 5 pixels.
    assert r["centres"].verdict == FAIL and r["centres"].counts == {"double hit": 7, "edge ownership": 11}
    assert findings_of(r["centres"])[("double hit", "double hit")] == {(i, i) for i in range(1, 8)}


# ------------------------------------------------------------------------------------------------ protocol 2

V2_ADAPTER = textwrap.dedent(r'''
    """Protocol 2: declares float positions and 8 alpha bits; replies "unsupported" to scenes whose id says so,
    else the clear colour as a GLCR image."""
    import json, struct, sys

    def reply(scene):
        if scene["id"].startswith("unsupported/"):
            return b"GLCU" + "no stipple patterns here".encode()
        w, h = scene["width"], scene["height"]
        pixel = bytes(round(c * 255) for c in scene["clear_color"])
        return struct.pack("<4sIII", b"GLCR", 1, w, h) + pixel * (w * h)

    if "--describe" in sys.argv:
        print(json.dumps({"protocol": 2, "name": "v2", "subpixel_bits": "float", "alpha_bits": 8,
                          "features": ["lines", "triangles"], "serve": "serve" in sys.argv}))
    elif "--serve" in sys.argv:
        for line in sys.stdin:
            data = reply(json.loads(line))
            sys.stdout.buffer.write(struct.pack("<Q", len(data)) + data)
            sys.stdout.buffer.flush()
    else:
        sys.stdout.buffer.write(reply(json.loads(sys.stdin.read())))
''')


@pytest.mark.parametrize("mode", ["serve", "one-shot"])
def test_unsupported_reply_is_a_skip_with_the_reason_and_the_next_scene_renders(tmp_path, mode):
    script = tmp_path / "v2.py"
    script.write_text(V2_ADAPTER)
    spec = f"exec:{shlex.quote(sys.executable)} {shlex.quote(str(script))}" + (" serve" if mode == "serve" else "")
    scenes = [canonical(tiny(how, i)) for i, how in enumerate(["ok", "unsupported", "ok"], 1)]
    summary = run_suite(scenes, [spec], tmp_path / "run")
    assert [r.verdict for r in summary.results] == [PASS, SKIP, PASS]
    assert summary.results[1].message == "skip: v2 does not support this scene: v2: no stipple patterns here"
    info = summary.backends[0].info
    assert info.subpixel_bits is None and info.alpha_bits == 8  # "float": the reference renders at 8 bits
    assert info.features == {"lines", "triangles"}  # protocol 2: taken literally


def test_protocol_1_features_cover_what_it_could_not_name(tmp_path):
    argv = describe_program(tmp_path, '''print(\'{"protocol": 1, "features": ["lines", "lighting"]}\')''')
    features = ExecBackend(argv).describe().features
    assert {"line_loops", "spot_lights", "two_sided_lighting", "local_viewer", "separate_specular",
            "rescale_normal"} <= features and "triangles" not in features and "depth_func" not in features


def test_python_backend_raising_unsupported_is_a_skip(tmp_path):
    from glconform.run import OpenedBackend, evaluate

    class Partial:
        name = "partial"

        def describe(self):
            return BackendInfo(name=self.name, kind="plugin", features=frozenset({"lines"}))

        def render(self, scene):
            raise Unsupported("lines below the viewport are beyond me")

        def close(self):
            pass

    backend = Partial()
    result = evaluate(canonical(tiny("ok")), OpenedBackend("partial", backend, backend.describe()), None, None)
    assert result.verdict == SKIP and result.message.endswith("lines below the viewport are beyond me")


def test_each_declarable_feature_is_needed_by_suite_scenes_and_skips_without_it():
    from glconform.backends.base import missing_features
    from glconform.run import suite_scenes
    from glconform.scene.features import FEATURES, scene_features
    scenes = suite_scenes()
    used = {f: [s for s in scenes if f in scene_features(s)] for f in FEATURES}
    new = ("line_loops", "two_sided_lighting", "separate_specular", "rescale_normal", "spot_lights", "local_viewer")
    assert all(used[f] for f in new), [f for f in new if not used[f]]
    # a rasterizer with lighting but no spot lights skips exactly the spot scenes, naming the feature
    lit = BackendInfo("lit", "plugin", features=frozenset(FEATURES) - {"spot_lights"})
    skipped = {s.id for s in scenes if missing_features(lit, s)}
    assert skipped == {s.id for s in used["spot_lights"]} and "examples/spot-light" in skipped
    assert missing_features(lit, next(s for s in scenes if s.id == "examples/spot-light")) == ["spot_lights"]


# ------------------------------------------------------------------------------------------------ protocol 3

def split_request(request: bytes) -> tuple[dict, bytes]:
    """A protocol-3 request's header (the first line, JSON) and the bytes after it, as docs/adapter-protocol.md
    section 3 lays them out."""
    line, _, payload = request.partition(b"\n")
    return json.loads(line), payload


def doubles(values) -> bytes:
    """Vertex tuples as little-endian IEEE 754 doubles, vertex after vertex (struct, not numpy)."""
    flat = [x for vertex in values for x in vertex]
    return struct.pack(f"<{len(flat)}d", *flat)


def test_protocol_3_request_is_a_json_header_then_the_arrays_as_little_endian_doubles():
    tri = Draw("triangles", ((1, 1, 0, 1), (7.1, 1e-300, 0.1, 1), (4, 5, -0.0, 1)),
               colors=((0.1, 0.2, 0.3, 1.0), (1.0, 0.5, 1 / 3, 0.25), (0.0, 0.0, 0.0, 1.0)),
               normals=((0.0, 0.0, 1.0), (1e-17, 2.0, 3.0), (-1.0, 0.0, 0.0)))
    line = Draw("lines", ((0.5, 0.5), (6.25, 4.75)))
    scene = scene_of(tri, line, id="test/v3")
    header, payload = split_request(binary_request(scene))
    # everything but the vertex arrays is the scene's canonical JSON, field for field
    assert {k: v for k, v in header.items() if k not in ("draws", "payload_bytes")} == \
        {k: v for k, v in json.loads(scene_request(scene)).items() if k != "draws"}
    f64 = lambda offset, components: {"offset": offset, "type": "float64", "components": components}
    # triangles: 3 positions (96 bytes) at 0, colours at 96, normals (3 x 3 x 8 = 72 bytes) at 192; then the line
    assert header["draws"] == [
        {"mode": "triangles", "count": 3, "positions": f64(0, 4), "colors": f64(96, 4), "normals": f64(192, 3)},
        {"mode": "lines", "count": 2, "positions": f64(264, 4), "colors": None, "normals": None}]
    assert header["payload_bytes"] == len(payload) == 264 + 64
    assert payload == (doubles(tri.positions) + doubles(tri.colors) + doubles(tri.normals)
                       + doubles(((0.5, 0.5, 0.0, 1.0), (6.25, 4.75, 0.0, 1.0))))  # -0.0, 1e-300 bit for bit


def test_describe_says_protocol_4_and_requests_follow_it(c_backend):
    assert c_backend.protocol == 4 and "protocol 4" in c_backend.describe().notes


def test_c_program_draws_the_same_from_protocol_3_and_json(softrast):
    scene = scene_of(Draw("triangle_strip", ((1, 1), (7, 1), (1, 7), (7, 6.5)),
                          ((1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1), (1, 1, 0, 0.5))),
                     Draw("line_loop", ((1.5, 1.5), (6.5, 2.5), (3.5, 6.5))), size=(9, 8))
    images = [subprocess.run([str(softrast)], input=request, capture_output=True, check=True).stdout
              for request in (binary_request(scene), scene_request(scene))]
    assert images[0] == images[1] and images[0][:4] == b"GLCR" and len(images[0]) == 16 + 9 * 8 * 4


def hand_built(header_changes=None, payload=None, draw_changes=None) -> bytes:
    """A protocol-3 request for one red line (2 vertices, positions only: 64 payload bytes), built here by hand
    and then broken as asked."""
    header = json.loads(scene_request(scene_of(Draw("lines", ((1.5, 1.5), (3.5, 1.5))), size=(4, 2))))
    draw = {"mode": "lines", "count": 2, "positions": {"offset": 0, "type": "float64", "components": 4},
            "colors": None, "normals": None}
    for key, value in (draw_changes or {}).items():
        if isinstance(value, dict):
            draw[key] = {**(draw[key] or {}), **value}
        else:
            draw[key] = value
    header.update({"draws": [draw], "payload_bytes": 64, **(header_changes or {})})
    if payload is None:
        payload = struct.pack("<8d", 1.5, 1.5, 0, 1, 3.5, 1.5, 0, 1)
    return json.dumps(header).encode() + b"\n" + payload


BAD_REQUESTS = {
    "type": (dict(draw_changes={"positions": {"type": "float32"}}),
             'scene field draws[0].positions.type: expected "float64"'),
    "components": (dict(draw_changes={"positions": {"components": 3}}),
                   "scene field draws[0].positions.components: expected 4"),
    "unaligned": (dict(draw_changes={"positions": {"offset": 4}}),
                  "scene field draws[0].positions.offset: expected a byte offset, a multiple of 8"),
    "outside": (dict(draw_changes={"positions": {"offset": 8}}),
                "scene field draws[0].positions.offset: expected 2 vertices x 4 float64 from byte 8 within the "
                "payload's 64 bytes"),
    "count": (dict(draw_changes={"count": 0}), "scene field draws[0].count: expected a vertex count, 1 or more"),
    "colours": (dict(draw_changes={"colors": {"offset": 0, "type": "float64", "components": 4}, "count": 3}),
                "scene field draws[0].positions.offset: expected 3 vertices x 4 float64 from byte 0 within the "
                "payload's 64 bytes"),
    "descriptor": (dict(draw_changes={"positions": "here"}),
                   "scene field draws[0].positions: expected a list of vectors or an array descriptor"),
    "nan": (dict(payload=struct.pack("<8d", 1.5, 1.5, 0, 1, 3.5, float("nan"), 0, 1)),
            "scene field draws[0].positions[1]: expected finite numbers"),
    "size": (dict(header_changes={"payload_bytes": -8}),
             "scene field payload_bytes: expected an integer 0 to 2147483648"),
}


@pytest.mark.parametrize("case", sorted(BAD_REQUESTS))
def test_c_program_names_the_field_of_a_bad_binary_request(softrast, case):
    changes, message = BAD_REQUESTS[case]
    request = hand_built(**changes)
    once = subprocess.run([str(softrast)], input=request, capture_output=True)
    assert once.returncode == 1 and once.stdout == b""
    assert once.stderr.decode() == f"softrast: {message}\n"  # one line, naming the field
    good = hand_built()
    served = subprocess.run([str(softrast), "--serve"], input=request + good, capture_output=True)
    length = int.from_bytes(served.stdout[:8], "little")
    assert served.stdout[8:8 + length] == b"GLCE" + message.encode()
    rest = served.stdout[8 + length:]
    if case == "size":  # without a valid size the next request cannot be found: the server replies and stops
        assert rest == b"" and served.returncode == 1 and b"stopping" in served.stderr
    else:  # the server goes on: the good request gets its image
        assert int.from_bytes(rest[:8], "little") == 16 + 4 * 2 * 4 and rest[8:12] == b"GLCR"
        assert served.returncode == 0


def test_c_program_reports_a_payload_shorter_than_announced(softrast):
    request = hand_built()[:-24]
    once = subprocess.run([str(softrast)], input=request, capture_output=True)
    assert once.returncode == 1
    assert once.stderr.decode() == ("softrast: scene field payload_bytes: 64 announced, 40 bytes follow the header "
                                    "line\n")
    served = subprocess.run([str(softrast), "--serve"], input=request, capture_output=True)
    assert served.stdout[8:] == b"GLCEscene field payload_bytes: 64 announced, the input ended after 40"
    assert served.returncode == 1


def test_a_bad_reply_to_a_binary_request_is_one_line_naming_the_field(tmp_path):
    """A protocol-3 server whose image header gives the wrong height: a BackendError whose first line names the
    field and the scene, then the program's stderr; the next scene renders."""
    script = tmp_path / "v3.py"
    script.write_text(textwrap.dedent(r'''
        import json, struct, sys
        if "--describe" in sys.argv:
            print(json.dumps({"protocol": 3, "name": "v3", "serve": True}))
            sys.exit()
        stdin = sys.stdin.buffer
        for line in stdin:
            header = json.loads(line)
            payload = stdin.read(header["payload_bytes"])
            w, h = header["width"], header["height"]
            bad = header["id"].startswith("bad/")
            sys.stderr.write(f"v3: {len(payload)} payload bytes\n")
            sys.stderr.flush()
            data = struct.pack("<4sIII", b"GLCR", 1, w, h + bad) + bytes(4 * w * (h + bad))
            sys.stdout.buffer.write(struct.pack("<Q", len(data)) + data)
            sys.stdout.buffer.flush()
    '''))
    with ExecBackend([sys.executable, str(script)], timeout=10) as backend:
        assert backend.serve and backend.protocol == 3
        with pytest.raises(BackendError) as caught:
            backend.render(tiny("bad"))
        first, *rest = str(caught.value).splitlines()
        assert first == "v3: image of 3x3; the scene is 3x2 (scene bad/case); stderr (last lines):"
        assert "v3: 64 payload bytes" in "\n".join(rest) and "Traceback" not in str(caught.value)
        assert backend.render(tiny("ok")).shape == (2, 3, 4)


# ------------------------------------------------------------------------------------------------ shared memory

SHARED_SERVER = r'''
import json, mmap, os, struct, sys
PROTOCOL = int(sys.argv[1])
LIMIT = int(sys.argv[2]) if sys.argv[2].isdigit() else None  # requests served, then exit 0
if "--describe" in sys.argv:
    print(json.dumps({"protocol": PROTOCOL, "name": "shm", "serve": True,
                      **({"shared_memory": True} if PROTOCOL == 4 else {})}))
    sys.exit()
fd = int(os.environ.get("GLCONFORM_SHARED_MEMORY_FD", "-1"))
sys.stderr.write(f"shm: descriptor {fd}\n")
for served, line in enumerate(sys.stdin.buffer):
    if served == LIMIT:  # quits without a word, as a server of a fixed number of scenes does, spoiling the payload
        os.pwrite(fd, bytes(64), 0)
        sys.exit(0)
    header = json.loads(line)
    place = header.get("shared_memory")
    if place is None:  # the payload follows on stdin
        payload = sys.stdin.buffer.read(header["payload_bytes"])
    else:
        memory = mmap.mmap(fd, place["bytes"])
        payload = memory[:header["payload_bytes"]]
    w, h, case = header["width"], header["height"], header["id"].split("/")[0]
    x0, y0 = struct.unpack_from("<2d", payload, header["draws"][0]["positions"]["offset"])
    pixel = bytes([int(x0 * 10), int(y0 * 10), place["image_offset"] % 251 if place else 0, 255])
    if case == "pipe":
        data = struct.pack("<4sIII", b"GLCR", 1, w, h) + pixel * (w * h)
    else:  # GLCS, also where no memory was offered (protocol 3): wrong
        if place is not None:
            memory[place["image_offset"]:place["image_offset"] + 4 * w * h] = pixel * (w * h)
        data = struct.pack("<4sIII", b"GLCS", 1, w, h + (case == "tall")) + b"x" * (case == "long")
    sys.stdout.buffer.write(struct.pack("<Q", len(data)) + data)
    sys.stdout.buffer.flush()
'''


def shared_scene(case: str, size=(3, 2), vertices=2) -> Scene:
    positions = tuple((0.5 + k % 7, 1.25 + (k % 5) / 4) for k in range(vertices))
    return scene_of(Draw("lines", positions), size=size, id=f"{case}/shared")


def test_a_protocol_4_server_takes_the_arrays_from_and_leaves_the_image_in_shared_memory(tmp_path):
    """The request's payload is in the memory (the server reads its first vertex there), the image is read from
    the offset the request gave, the memory grows for a larger scene, and a GLCS reply of the wrong size or with
    bytes after its header is one line naming what is wrong, after which the next scene renders."""
    script = tmp_path / "shm.py"
    script.write_text(SHARED_SERVER)
    with ExecBackend([sys.executable, str(script), "4"], timeout=10) as backend:
        assert backend.shared_memory and "serve, protocol 4, shared memory" in backend.describe().notes
        small = backend.render(shared_scene("ok"))
        # payload bytes: 2 positions x 4 doubles = 64, so the image is at byte 64 (64 % 251 = 64)
        assert small.shape == (2, 3, 4) and (small == (5, 12, 64, 255)).all()
        big = backend.render(shared_scene("ok", size=(40, 30), vertices=1000))  # 32000 bytes: 32000 % 251 = 123
        assert big.shape == (30, 40, 4) and (big == (5, 12, 123, 255)).all()
        assert (backend.render(shared_scene("pipe")) == (5, 12, 64, 255)).all()  # GLCR through the pipe still
        for case, reason in (("tall", "image of 3x3; the scene is 3x2"),
                             ("long", "GLCS reply of 17 bytes; expected its 16-byte header alone")):
            with pytest.raises(BackendError) as caught:
                backend.render(shared_scene(case))
            assert str(caught.value).splitlines()[0].startswith(f"shm: {reason} (scene {case}/shared); stderr")
        assert (backend.render(shared_scene("ok")) == (5, 12, 64, 255)).all()
        assert backend._server.exchanges == 6  # one server all along
    with ExecBackend([sys.executable, str(script), "4"], timeout=10, shared_memory=False) as backend:
        assert not backend.shared_memory and "shared memory" not in backend.describe().notes
        assert (backend.render(shared_scene("pipe")) == (5, 12, 0, 255)).all()  # the payload came on stdin


def test_a_server_that_quits_is_restarted_on_the_same_shared_memory(tmp_path):
    """A server serving two scenes, then exiting with status 0 on the third request (after zeroing the memory's
    first bytes): a fresh server gets the same memory and the request again, its payload written anew, and the
    image is that scene's."""
    script = tmp_path / "shm.py"
    script.write_text(SHARED_SERVER)
    with ExecBackend([sys.executable, str(script), "4", "2"], timeout=10) as backend:
        first = backend._start_server()
        for case in ("ok", "ok"):
            assert (backend.render(shared_scene(case)) == (5, 12, 64, 255)).all()
        big = backend.render(shared_scene("ok", size=(40, 30), vertices=1000))
        assert (big == (5, 12, 123, 255)).all() and backend._server is not first


def test_a_glcs_reply_to_a_request_without_shared_memory_is_an_error(tmp_path):
    script = tmp_path / "shm.py"
    script.write_text(SHARED_SERVER)
    with ExecBackend([sys.executable, str(script), "3"], timeout=10) as backend:
        assert backend.protocol == 3 and not backend.shared_memory
        assert (backend.render(shared_scene("pipe")) == (5, 12, 0, 255)).all()
        with pytest.raises(BackendError, match="a GLCS reply .image in shared memory., but this request offered "
                                               "no shared memory"):
            backend.render(shared_scene("ok"))


def serve_with_memory(softrast: Path, memory_bytes: int | None, requests: bytes,
                      payload: bytes = b"") -> tuple[list[bytes], subprocess.CompletedProcess, bytes]:
    """softrast --serve given a fresh shared memory of memory_bytes (None: none) holding `payload` at byte 0: its
    replies, split by their length prefixes, the process, and the memory's bytes after it ended."""
    fd = os.memfd_create("test")
    try:
        os.ftruncate(fd, memory_bytes or 0)
        os.pwrite(fd, payload, 0)
        env = {k: v for k, v in os.environ.items() if k != SHARED_MEMORY_FD}
        if memory_bytes is not None:
            env[SHARED_MEMORY_FD] = str(fd)
        done = subprocess.run([str(softrast), "--serve"], input=requests, capture_output=True, env=env,
                              pass_fds=(fd,), timeout=30)
        replies, out = [], done.stdout
        while out:
            length = int.from_bytes(out[:8], "little")
            replies.append(out[8:8 + length])
            out = out[8 + length:]
        memory = os.pread(fd, memory_bytes or 0, 0)
    finally:
        os.close(fd)
    return replies, done, memory


LINE_PAYLOAD = struct.pack("<8d", 1.5, 1.5, 0, 1, 3.5, 1.5, 0, 1)  # hand_built's line: pixels (1, 1) to (3, 1)


def shared_header(**place) -> bytes:
    return hand_built(header_changes={"shared_memory": place}, payload=b"")


BAD_SHARED = {
    "no memory": (None, {"bytes": 96, "image_offset": 64},
                  "scene field shared_memory: this server was given no shared memory (GLCONFORM_SHARED_MEMORY_FD is "
                  "not set)"),
    "larger than the memory": (96, {"bytes": 128, "image_offset": 64},
                               "scene field shared_memory.bytes: expected an integer 1 to the shared memory's 96 "
                               "bytes"),
    "over the payload": (96, {"bytes": 96, "image_offset": 56},
                         "scene field shared_memory.image_offset: expected a multiple of 8 from the payload's end "
                         "(byte 64) with the 4x2 image's 32 bytes within the 96 bytes"),
    "past the end": (96, {"bytes": 96, "image_offset": 72},
                     "scene field shared_memory.image_offset: expected a multiple of 8 from the payload's end "
                     "(byte 64) with the 4x2 image's 32 bytes within the 96 bytes"),
}


def test_c_program_draws_into_the_shared_memory(softrast):
    """Version 4 on the program side: the payload read from the memory, the image written at image_offset, a GLCS
    reply; the same pixels as the GLCR reply to the same request through the pipe."""
    replies, done, memory = serve_with_memory(softrast, 96, shared_header(bytes=96, image_offset=64) + hand_built(),
                                              LINE_PAYLOAD)
    assert done.returncode == 0, done.stderr
    shared, piped = replies
    assert shared == b"GLCS" + struct.pack("<III", 1, 4, 2) and piped[:16] == b"GLCR" + struct.pack("<III", 1, 4, 2)
    assert memory[64:] == piped[16:] and memory[:64] == LINE_PAYLOAD
    assert covered(np.frombuffer(memory[64:], np.uint8).reshape(2, 4, 4)) == {(1, 1), (2, 1), (3, 1)}


@pytest.mark.parametrize("case", sorted(BAD_SHARED))
def test_c_program_names_the_field_of_a_bad_shared_memory_request(softrast, case):
    memory_bytes, place, message = BAD_SHARED[case]
    replies, done, _ = serve_with_memory(softrast, memory_bytes, shared_header(**place) + hand_built(), LINE_PAYLOAD)
    assert replies[0] == b"GLCE" + message.encode()
    assert replies[1][:4] == b"GLCR" and done.returncode == 0  # nothing of it was on stdin: the server goes on
