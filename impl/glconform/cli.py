"""The `glconform` command: a thin front end over the library (each subcommand calls one function)."""

from __future__ import annotations

import argparse
import json
import sys


def _cmd_schema(args) -> int:
    from .scene import scene_schema
    print(json.dumps(scene_schema(), indent=2))
    return 0


def _cmd_render(args) -> int:
    from .backends.registry import open_backend
    from .imagefile import write_image
    from .scene import load_scene
    scene = load_scene(args.scene)
    backend = open_backend(args.backend)
    try:
        image = backend.render(scene)
    finally:
        backend.close()
    write_image(args.out, image)
    print(f"{args.out}: {scene.width}x{scene.height} from {backend.name}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="glconform", description="OpenGL conformance and golden-image tests")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("schema", help="print the JSON Schema of scene files")
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("render", help="render one scene file with one backend to a PNG")
    p.add_argument("scene")
    p.add_argument("--backend", default="reference")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_cmd_render)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .scene import SceneError
    from .imagefile import ImageFileError
    try:
        return args.func(args)
    except (SceneError, ImageFileError) as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
