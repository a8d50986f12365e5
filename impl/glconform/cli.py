"""The `glconform` command: a thin front end over the library (each subcommand calls one function)."""

from __future__ import annotations

import argparse
import json
import os
import sys


def _cmd_schema(args) -> int:
    from .scene import scene_schema
    print(json.dumps(scene_schema(), indent=2))
    return 0


def _scene_arg(text: str):
    """A scene file, or the id of a suite scene (e.g. examples/line): an installed package has no scene files at
    hand."""
    from pathlib import Path
    from .scene import load_scene
    if Path(text).is_file() or text.endswith(".json"):
        return load_scene(text)
    from .run import suite_scenes
    family = text.split("/", 1)[0]
    from .run.selection import check_family_names
    check_family_names([family])
    found = [s for s in suite_scenes([family]) if s.id == text]
    if not found:
        raise ValueError(f"{text}: neither a scene file nor a scene id of family {family} "
                         f"(glconform run --family {family} lists them in its report)")
    return found[0]


def _cmd_render(args) -> int:
    from .backends.registry import open_backend
    from .imagefile import write_image
    scene = _scene_arg(args.scene)
    backend = open_backend(args.backend)
    try:
        image = backend.render(scene)
    finally:
        backend.close()
    write_image(args.out, image)
    print(f"{args.out}: {scene.width}x{scene.height} from {backend.name}")
    return 0


def _cmd_compare(args) -> int:
    import dataclasses
    import numpy as np
    from .backends.base import check_image
    from .compare import CATEGORIES
    from .imagefile import write_image
    from .report.images import CATEGORY_COLOURS
    from .run import open_backends, reference_bits
    from .run.convention import judged_bits
    from .run.golden import expected_image
    from .run.runner import backend_tolerance, judge_scene
    scene = _scene_arg(args.scene)
    opened = open_backends([args.backend])[0]  # probes its conventions as a run does
    if opened.backend is None:
        raise ValueError(f"backend {args.backend}: {opened.error}")
    try:  # judged as a run judges it, against the reference rendered live by the backend's conventions
        tolerance = backend_tolerance(scene, opened, _tolerance_overrides(args))
        bits, backend_bits = judged_bits(opened.subpixel, reference_bits(opened.info))
        expected = expected_image(scene, bits, None, opened.tie_rule, opened.reading)
        actual = check_image(opened.backend.render(scene), scene, opened.name)
        result = judge_scene(scene, opened, expected, actual, tolerance, bits, backend_bits)
    finally:
        opened.backend.close()
    v, info, rule = result.verdict, opened.info, opened.tie_rule
    if args.out_map:
        palette = np.array([CATEGORY_COLOURS[name] for name in CATEGORIES], np.uint8)
        write_image(args.out_map, palette[result.category_map])
    if args.json:
        print(json.dumps({"scene": scene.id, "backend": info.name, "subpixel_bits": bits, "tie_rule": rule,
                          **v.to_dict()},
                         indent=2, default=list))
        return 0 if v.verdict != "fail" else 1
    print(f"{scene.id} ({scene.width}x{scene.height}) on {info.name}: reference at {bits} subpixel bits, "
          f"fill convention {rule}")
    print(f"backend notes: {info.notes}")
    print(v.message)
    for f in v.findings:
        print(f"  [{f.category}] {f.message}")
    print("stats: " + ", ".join(f"{k} {val:.4g}" for k, val in v.stats.items()))
    print("tolerance: " + ", ".join(f"{k}={val}" for k, val in dataclasses.asdict(v.tolerance).items()))
    if args.out_map:
        print(f"category map: {args.out_map}")
    return 0 if v.verdict != "fail" else 1


def _cmd_backends(args) -> int:
    from .backends.registry import format_listing, list_backends
    from .run.check import check_backend
    listings = list_backends(describe=not args.no_probe, specs=args.backend)
    checks = [check_backend(spec) for spec in args.backend]  # asked for by name: checked even with --no-probe
    if args.json:
        print(json.dumps([item.to_dict() for item in listings] + [{"check": c.to_dict()} for c in checks],
                         indent=2))
    else:
        print("\n".join([format_listing(listings)] + [c.format() for c in checks]))
    return 0 if all(c.ok for c in checks) else 1


def _cmd_report(args) -> int:
    from pathlib import Path
    from .report import ReportError, build_history, build_report
    try:
        if len(args.runs) > 1:
            if not args.out:
                print("glconform report: a report of several runs needs --out DIR", file=sys.stderr)
                return 2
            page = build_history([Path(r) for r in args.runs], Path(args.out))
        else:
            page = build_report(Path(args.runs[0]), Path(args.out) if args.out else None, jobs=os.cpu_count() or 1)
    except ReportError as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 2
    print(page)
    return 0


def _cmd_repro(args) -> int:
    from .report.repro import ReproError, write_repro
    try:
        print(write_repro(args.scene, args.backend, args.out, args.at))
    except ReproError as e:
        print(f"glconform repro: {e}", file=sys.stderr)
        return 2
    return 0


def _cmd_run(args) -> int:
    from pathlib import Path
    from .run import default_backend_names
    from .run.paths import Paths
    from .run.runner import start_run_workers
    from .run.selection import check_backend_names
    from .run.shard import Shard
    from .run.store import RunSettings, resume_dir
    run_dir = None
    if args.resume:  # what to run comes from the run's own run.json
        run_dir = resume_dir(Path(args.out), args.resume)
        settings = RunSettings.read(run_dir)
    else:
        check_backend_names(args.backend)
        if args.shard:
            Shard.parse(args.shard)  # a bad K/N is refused before any directory is made
        paths = Paths.resolve(args.references, args.expectations)
        settings = RunSettings(args.family, args.backend or default_backend_names(),
                               str(paths.references) if paths.references else None, str(paths.expectations),
                               _tolerance_overrides(args), args.timeout, args.shard)
    started = start_run_workers(args.jobs, len(settings.backends))  # they start while the scenes are built
    try:
        return _run_and_report(args, settings, run_dir, started)
    finally:
        if started is not None:
            started.stop()


def _run_and_report(args, settings, run_dir, started) -> int:
    """The suite's scenes on the settings' backends (in the run directory `run_dir` to resume, else a new one),
    then the report and the summary."""
    from pathlib import Path
    from .run import Progress, run_suite, suite_scenes
    from .run.runner import RunInterrupted
    from .run.shard import Shard
    from .run.store import ResultLog, create_run_dir
    scenes = suite_scenes(settings.families)  # a bad family is refused before any directory is made
    shard = Shard.parse(settings.shard) if settings.shard else None
    if shard is not None:
        scenes = shard.select(scenes)  # an empty shard is a valid part of a fleet: it merges as nothing
    if not args.resume:
        run_dir = create_run_dir(Path(args.out), args.run_id, args.force)
        settings.write(run_dir)
    names = settings.backends
    references = Path(settings.references) if settings.references else None
    done = sum(len(v) for v in ResultLog(run_dir).read().results.values()) if args.resume else 0
    progress = Progress(len(scenes) * len(names) - done)
    by_id = {s.id: s for s in scenes}
    part_workers = []  # the report's processes, started while the run's last worker finishes

    def start_report_workers() -> None:
        from .report import start_part_workers
        part_workers.append(start_part_workers(args.jobs))
    try:
        try:
            summary = run_suite(scenes, names, run_dir, references, Path(settings.expectations),
                                settings.tolerance, progress.step, jobs=args.jobs, timeout=settings.timeout,
                                resume=bool(args.resume), started=started, meanwhile=start_report_workers)
        except RunInterrupted as e:
            from .report import build_report
            index = build_report(run_dir, scenes=by_id)
            print(("\n" if progress.tty else "") +
                  f"glconform: interrupted: {len(e.summary.results)} of {len(scenes) * len(names)} results kept "
                  f"in {run_dir} (report {index}); finish it with: glconform run --resume {run_dir}",
                  file=sys.stderr)
            return 130
        from .report import build_report
        # the scenes and the record results.json was just written from
        index = build_report(run_dir, scenes=by_id, jobs=args.jobs, recorded=summary.recorded,
                             scene_json=summary.scene_json, part_workers=part_workers[0] if part_workers else None)
    finally:
        for pool in part_workers:
            if pool is not None:
                pool.shutdown()
    lines = [f"shard {shard}: {len(scenes)} scene(s); merge the shards with: glconform merge OUT RUN..."] \
        if shard is not None else []
    lines.append("references: " + (f"golden images from {references}" if references else "rendered live"))
    return _print_run(args, summary, index, Path(settings.expectations), lines)


def _print_run(args, summary, index, expectations, lines: list[str]) -> int:
    """The summary table, then `lines` (what the run was: shard, references), failures and the report's path."""
    from pathlib import Path
    from .run import format_summary
    print(format_summary(summary))
    for line in lines:
        print(line)
    for opened in summary.backends:
        if opened.error:
            print(f"backend {opened.name}: {opened.error}")
    new = summary.new_failures
    if args.update_expectations:
        from .run.expectations import update_from_results
        previous = {b.name: b.expectations for b in summary.backends if b.expectations is not None}
        for path in update_from_results(expectations, summary.results, previous):
            print(f"wrote {path}")
        print(f"{len(summary.results)} results, {len(new)} new failure(s) recorded as known failures")
        new = []
    else:
        print(f"{len(summary.results)} results, {len(new)} new failure(s) (not in {expectations}/)")
    for r in new[:20]:
        print(f"  new failure: {r.backend} {r.scene_id}: {r.message}")
    print(f"report: {Path(index).resolve()}")
    return 1 if new else 0


def _cmd_merge(args) -> int:
    from pathlib import Path
    from .report import build_report
    from .run.merge import merge_runs
    results = merge_runs(Path(args.out), [Path(r) for r in args.runs])
    index = build_report(Path(args.out), jobs=os.cpu_count() or 1)
    print(f"{results}: merged {len(args.runs)} run(s)")
    print(f"report: {Path(index).resolve()}")
    return 0


def _seconds(text: str) -> float:
    from .run.store import parse_timeout
    try:
        return parse_timeout(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _tolerance_overrides(args) -> dict:
    from .compare.tolerance import tolerance_overrides
    return tolerance_overrides(lambda name: getattr(args, name, None))


def _add_tolerance_options(p) -> None:
    from .compare.tolerance import tolerance_options
    for name, flag, kwargs in tolerance_options():
        p.add_argument(flag, dest=name, **kwargs)


def _cmd_references(args) -> int:
    from .run.golden import GoldenStore
    from .run import suite_scenes
    from .run.paths import Paths
    root = Paths.resolve(args.references).references
    if root is None:
        raise ValueError("references update: no golden store here; give --references DIR "
                         "(or set references in [tool.glconform] of pyproject.toml)")
    scenes = suite_scenes(args.family)
    counts = GoldenStore(root).update(scenes, args.mode)
    print(f"{root}: {counts['written']} written, {counts['kept']} kept ({len(scenes)} scenes)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="glconform", description="OpenGL conformance and golden-image tests")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("schema", help="print the JSON Schema of scene files")
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("render", help="render one scene file with one backend to a PNG")
    p.add_argument("scene", help="a scene file, or a suite scene's id (e.g. examples/line)")
    p.add_argument("--backend", default="reference")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("compare", help="render one scene with the reference and a backend, print the verdict "
                                       "and write the category map")
    p.add_argument("scene", help="a scene file, or a suite scene's id (e.g. examples/line)")
    p.add_argument("--backend", required=True, metavar="NAME")
    p.add_argument("--out-map", metavar="MAP.png", help="write the per-pixel categories as a colour PNG")
    p.add_argument("--json", action="store_true", help="print the verdict as JSON")
    _add_tolerance_options(p)
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("backends", help="list every known backend: GL strings and subpixel bits of the available "
                                        "ones, reason and install command of the others")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--no-probe", action="store_true", help="do not open the built-in backends (no GL strings); --backend SPECs "
                                                        "are still checked")
    p.add_argument("--backend", action="append", default=[], metavar="SPEC",
                   help="also check exec:PATH [ARGS] or package.module:factory (repeatable): its describe output, "
                        "and one scene (examples/unlit-triangle, or examples/line without triangles) rendered and "
                        "compared with the reference")
    p.set_defaults(func=_cmd_backends)

    p = sub.add_parser("report", help="build the HTML report of a run, or of several runs (a column per run, "
                                      "regressions and fixes between consecutive runs)")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories (reports/<run-id>) or results.json, "
                                                          "oldest first")
    p.add_argument("--out", help="output directory (default: the run directory; required for several runs)")
    p.set_defaults(func=_cmd_report)
    p = sub.add_parser("repro", help="write a standalone C program (OSMesa or EGL) that draws a scene as a Mesa "
                                     "backend does and prints the pixels around the finding")
    p.add_argument("scene", help="a scene file (JSON) or a suite scene id")
    p.add_argument("--backend", required=True, help="osmesa-llvmpipe, osmesa-softpipe, egl-llvmpipe, egl-softpipe")
    p.add_argument("--out", help="the C file to write (default: print it)")
    p.add_argument("--at", metavar="X,Y", help="the pixel to print around (default: the worst pixel of a compare)")
    p.set_defaults(func=_cmd_repro)
    p = sub.add_parser("run", help="the main job: run the suite on every backend and write the HTML report")
    p.add_argument("--backend", action="append", default=[], metavar="NAME",
                   help="backend to check (repeatable; default: reference, classic and every available GL backend)")
    p.add_argument("--family", action="append", default=[], help="only these families (repeatable)")
    p.add_argument("--out", default="reports", help="where run directories are written (default: reports)")
    p.add_argument("--run-id", default=None, help="name of the run directory: letters, digits, '.', '_', '-' "
                                                  "(default: date, time and a random suffix)")
    p.add_argument("--force", action="store_true", help="overwrite the run directory --run-id names if it exists")
    p.add_argument("--resume", metavar="RUN", help="finish an interrupted run (a run directory, or a run id under "
                                                   "--out): the scenes it has not done yet, with its own settings")
    p.add_argument("--references", default=None, metavar="DIR",
                   help="compare with the golden references in DIR (default: [tool.glconform] references of the "
                        "project's pyproject.toml; none: the reference renders live)")
    p.add_argument("--expectations", default=None, metavar="DIR",
                   help="known-failure files (default: [tool.glconform] expectations, else ./glconform-expectations)")
    p.add_argument("--shard", default=None, metavar="K/N",
                   help="run only shard K of N (a stable hash of the scene id); merge shards with glconform merge")
    p.add_argument("--timeout", type=_seconds, default=None, metavar="SECONDS",
                   help="how long one scene may take on a backend before it is an error (default: 120 GL, 30 exec)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="backends checked side by side in worker processes (default: the number of cores)")
    p.add_argument("--update-expectations", action="store_true",
                   help="write each backend's known-failure file from this run's failures")
    _add_tolerance_options(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("references", help="golden reference images")
    rsub = p.add_subparsers(dest="action", required=True)
    u = rsub.add_parser("update", help="write golden references of the suite's scenes")
    mode = u.add_mutually_exclusive_group()
    for m, doc in (("missing", "only absent goldens (default)"), ("changed", "also stale or differing ones"),
                   ("all", "every golden")):
        mode.add_argument(f"--{m}", dest="mode", action="store_const", const=m, help=doc)
    u.set_defaults(mode="missing", func=_cmd_references)
    u.add_argument("--family", action="append", default=[])
    u.add_argument("--references", default=None, metavar="DIR",
                   help="the golden store (default: [tool.glconform] references of the project's pyproject.toml)")

    p = sub.add_parser("merge", help="merge the run directories of a sharded run into one (results.json, images, "
                                     "report)")
    p.add_argument("out", help="the merged run directory to write")
    p.add_argument("runs", nargs="+", metavar="RUN", help="run directories (e.g. one per shard)")
    p.set_defaults(func=_cmd_merge)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .scene import SceneError
    from .imagefile import ImageFileError
    from .backends.base import BackendError, BackendUnavailable
    from .run.expectations import ExpectationError
    from .run.golden import GoldenError
    try:
        return args.func(args)
    except (SceneError, ImageFileError, GoldenError, ExpectationError, ValueError) as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 2
    except (BackendError, BackendUnavailable) as e:
        print(f"glconform: {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # output piped into head and the like
        sys.stderr.close()
        return 0
    except OSError as e:  # read-only or full output, --out naming a file: one line, never a traceback
        print(f"glconform: {e}", file=sys.stderr)
        return 2
    except RecursionError:
        print("glconform: input nested too deeply to read (a scene or results file nests a few levels)",
              file=sys.stderr)
        return 2
    except MemoryError:
        print("glconform: out of memory (a scene too large for this machine?); see README, Reliability",
              file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("\nglconform: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
