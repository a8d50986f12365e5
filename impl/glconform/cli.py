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


def _cmd_backends(args) -> int:
    from .backends.registry import format_listing, list_backends
    listings = list_backends(describe=not args.no_probe)
    if args.json:
        print(json.dumps([item.to_dict() for item in listings], indent=2))
    else:
        print(format_listing(listings))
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

    p = sub.add_parser("backends", help="list every known backend: GL strings and subpixel bits of the available "
                                        "ones, reason and install command of the others")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--no-probe", action="store_true", help="do not open the available backends (no GL strings)")
    p.set_defaults(func=_cmd_backends)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .scene import SceneError
    from .imagefile import ImageFileError
    from .backends.base import BackendError, BackendUnavailable
    try:
        return args.func(args)
    except (SceneError, ImageFileError) as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 2
    except (BackendError, BackendUnavailable) as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
