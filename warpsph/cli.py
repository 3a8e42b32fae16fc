"""Command line: ``warpsph run | validate | export | render | schema``.

Bad input ends with one line on stderr and exit code 2; a diverged run with exit code 3.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from warpsph.config import Scene, load_scene, scene_schema
from warpsph.errors import ConfigError, SimulationDiverged

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C


def _scene(args: argparse.Namespace) -> Scene:
    overrides = list(args.set or [])
    if getattr(args, "end_time", None) is not None:
        overrides.append(f"time.end_time={args.end_time}")
    if getattr(args, "device", None) is not None:
        overrides.append(f"device={args.device}")
    return load_scene(args.config, overrides)


def run_dir(scene: Scene, out: str | None) -> Path:
    """``--out DIR`` if given, else ``<output.directory>/<scene name>``."""
    return Path(out) if out else Path(scene.output.directory) / scene.name


def cmd_run(args: argparse.Namespace) -> int:
    from warpsph.run import run_scene

    if args.resume:  # the run's own resolved scene; only its end time may change
        out = Path(args.out or args.config)
        args.config = str(out / "scene.resolved.yaml")
        scene = _scene(args)
    else:
        scene = _scene(args)
        out = run_dir(scene, args.out)
    manifest = run_scene(scene, out, progress=not args.quiet, low_disk_ok=args.low_disk_ok, resume=args.resume)
    print(
        f"{manifest['status']}: {manifest['particles']} particles, {manifest['steps']} steps, "
        f"{manifest['simulated_time_s']:.4g} s simulated in {manifest['wall_time_s']:.1f} s on "
        f"{manifest['device']}; density error max {manifest['density_error']['max']:.2e} → {out}"
    )
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    scene = _scene(args)
    print(f"{args.config}: valid scene {scene.name!r}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from warpsph.io.export import export_run

    if args.to is None and not args.surface:
        raise ConfigError("export: give --to usd|vtu, --surface, or both")
    count = export_run(Path(args.run_dir), args.to, args.surface)
    what = " with surfaces" if args.surface else ""
    print(f"exported {count} frames of {args.run_dir}{what} as {args.to or 'its usd/vtu formats'}")
    return 0


def parse_size(text: str) -> tuple[int, int]:
    width, sep, height = text.partition("x")
    if not (sep and width.isdigit() and height.isdigit()):
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1280x720")
    return int(width), int(height)


def parse_frames(text: str) -> slice:
    start, sep, stop = text.partition(":")
    if not sep or not all(part.isdigit() or part == "" for part in (start, stop)):
        raise argparse.ArgumentTypeError(f"{text!r}: expected A:B (frame indices, B excluded; either may be empty)")
    return slice(int(start) if start else None, int(stop) if stop else None)


def cmd_render(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from warpsph.config import Render
    from warpsph.io.export import run_frames, run_scene_file
    from warpsph.render import render_frames

    run_dir = Path(args.run_dir)
    scene = run_scene_file(run_dir)
    options = (scene.output.render or Render()).model_dump()
    given = (("size", args.size), ("fps", args.fps), ("color", args.color), ("style", args.style))
    options.update({k: v for k, v in given if v})
    try:
        options = Render.model_validate(options)
    except ValidationError as exc:
        raise ConfigError(f"render: {exc.errors()[0]['loc'][0]}: {exc.errors()[0]['msg']}") from None
    frames = list(enumerate(run_frames(run_dir)))[args.frames or slice(None)]
    result = render_frames(run_dir, scene, frames, options, progress=not args.quiet)
    print(
        f"rendered {result['png']} frames to {run_dir / 'png'}" + (f" and {result['mp4']}" if "mp4" in result else "")
    )
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(scene_schema(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="warpsph", description="SPH fluids as NVIDIA Warp kernels.")
    sub = top.add_subparsers(dest="command", required=True)

    def scene_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", help="scene YAML file")
        p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scene key, e.g. time.cfl=0.3")

    run = sub.add_parser("run", help="simulate a scene and write its frames")
    scene_args(run)
    run.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out (or CONFIG, a run directory) from its newest checkpoint; --end-time extends it",
    )
    run.add_argument("--end-time", type=float, help="simulated seconds (overrides time.end_time)")
    run.add_argument("--device", help="cpu or cuda:N (overrides device)")
    run.add_argument("--out", help="run directory (default: <output.directory>/<name>)")
    run.add_argument(
        "--low-disk-ok", action="store_true", help="warn instead of refusing when the outputs may not fit the disk"
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    validate = sub.add_parser("validate", help="check a scene file")
    scene_args(validate)
    validate.set_defaults(func=cmd_validate)

    export = sub.add_parser("export", help="write a finished run's stored frames as USD or VTU, or add surfaces")
    export.add_argument("run_dir", help="folder a run wrote")
    export.add_argument("--to", choices=("usd", "vtu"))
    export.add_argument(
        "--surface", action="store_true", help="reconstruct each frame's surface mesh (to --to, else the run's formats)"
    )
    export.set_defaults(func=cmd_export)

    render = sub.add_parser("render", help="render a finished run to PNG frames and an MP4, off-screen")
    render.add_argument("run_dir", help="folder a run wrote")
    render.add_argument("--size", type=parse_size, help="WIDTHxHEIGHT in pixels (default 1280x720)")
    render.add_argument("--fps", type=float, help="movie frame rate (default the run's fps)")
    render.add_argument("--frames", type=parse_frames, help="A:B, frame indices to render (B excluded)")
    render.add_argument("--color", choices=("velocity", "position", "speed", "density", "pressure"))
    render.add_argument("--style", choices=("particles", "surface"), help="spheres, or the reconstructed surface")
    render.add_argument("--quiet", action="store_true", help="no progress bar")
    render.set_defaults(func=cmd_render)

    schema = sub.add_parser("schema", help="print the JSON Schema of scene files")
    schema.set_defaults(func=cmd_schema)
    return top


def main(argv: list[str] | None = None) -> int:
    return run(parser(), argv)


def run(top: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and dispatch; bad input → one line on stderr and exit 2, divergence → exit 3."""
    args = top.parse_args(argv)
    try:
        if args.command in ("run", "render", "export", "study", "batch"):
            from warpsph.device import init_warp

            init_warp()
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        print(f"diverged: {exc.criterion}: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except KeyboardInterrupt as exc:
        print(f"interrupted: {exc or 'every finished frame is kept'}", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
