"""Command line: ``warpsph run | validate | export | render | study | batch | schema``.

Bad input (a usage error included) ends with one line on stderr and exit code 2; a diverged run
with exit code 3; Ctrl-C with one line saying what was interrupted and how to go on, exit code 130.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import json
import math
import signal
import sys
from pathlib import Path

import warpsph
from warpsph.atomic import atomic_write_json
from warpsph.config import Scene, scene_schema
from warpsph.errors import ConfigError, SimulationDiverged
from warpsph.paths import Mode, claim, resolve
from warpsph.reader import RESOLVED_SCENE, load_scene

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C


class Parser(argparse.ArgumentParser):
    """argparse, with a usage error as one line (``error: warpsph run: …``) and exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"error: {self.prog}: {message}; see {self.prog} --help\n")


def finite(text: str) -> float:
    """A command-line number: finite, as every number of a scene is."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _scene(args: argparse.Namespace) -> Scene:
    overrides = list(args.set or [])
    if getattr(args, "end_time", None) is not None:
        overrides.append(f"time.end_time={args.end_time!r}")
    if getattr(args, "device", None) is not None:
        overrides.append(f"device={json.dumps(args.device)}")
    return load_scene(args.config, overrides)


def run_dir(scene: Scene, out: str | None) -> Path:
    """``--out DIR`` if given, else ``<output.directory>/<scene name>`` (:func:`warpsph.paths.resolve`)."""
    if out:
        return resolve(Path(out), None, "--out")
    return resolve(Path(scene.output.directory), scene.name, "name")


def mode_of(args: argparse.Namespace) -> Mode:
    return "resume" if args.resume else "overwrite" if args.overwrite else "new"


def _run_scene_and_folder(args: argparse.Namespace) -> tuple[Scene, Path]:
    if args.resume:  # the run's own resolved scene; only its end time may change
        out = resolve(Path(args.out or args.config), None, "--out" if args.out else "run folder")
        args.config = str(out / RESOLVED_SCENE)
        if not Path(args.config).is_file():
            raise ConfigError(f"--resume: {out} holds no run to resume ({RESOLVED_SCENE} missing); run the scene first")
        return _scene(args), out
    scene = _scene(args)
    return scene, run_dir(scene, args.out)


def cmd_run(args: argparse.Namespace) -> int:
    from warpsph.run import run_scene

    scene, out = _run_scene_and_folder(args)
    manifest = run_scene(scene, out, progress=not args.quiet, low_disk_ok=args.low_disk_ok, mode=mode_of(args))
    print(
        f"{manifest['status']}: {manifest['particles']} particles, {manifest['steps']} steps, "
        f"{manifest['simulated_time_s']:.4g} s simulated in {manifest['wall_time_s']:.1f} s on "
        f"{manifest['device']}; density error max {manifest['density_error']['max']:.2e} → {out}"
    )
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """The preflight of ``run`` with the same arguments: every check before its first step."""
    from warpsph.device import init_warp
    from warpsph.preflight import preflight

    init_warp()
    scene, out = _run_scene_and_folder(args)
    plan = preflight(scene, out, None, mode_of(args), args.low_disk_ok)
    for line in plan.warnings:
        print(f"warning: {line}", file=sys.stderr)
    print(f"{args.config}: valid scene {scene.name!r}: {plan.summary()}; on {plan.device} → {out}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from warpsph.io.export import export_run

    if args.to is None and not args.surface:
        raise ConfigError("export: give --to usd|vtu, --surface, or both")
    run = resolve(Path(args.run_dir), None, "export")
    with claim(run, "resume", "export"):
        count = export_run(run, args.to, args.surface)
    what = " with surfaces" if args.surface else ""
    print(f"exported {count} frames of {run}{what} as {args.to or 'its usd/vtu formats'}")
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


@contextlib.contextmanager
def derived_output(run: Path, out: str | None, overwrite: bool, command: str, marker: str, record: dict):
    """The folder a command that reads a run writes into, locked for it: the run's own (``out``
    None), or ``out``, a folder of its own, marked by ``marker`` (so that ``--overwrite`` may replace
    it whole) holding ``record``."""
    target = run if out is None else resolve(Path(out), None, "--out")
    if target == run:
        held = claim(run, "resume", command)
    else:
        again = "pass --overwrite to replace it whole, or choose another folder"
        held = claim(target, "overwrite" if overwrite else "new", f"{command} --out", again)
    with held:
        if target != run:
            atomic_write_json(target / marker, {"run": str(run), **record})
        yield target


def cmd_render(args: argparse.Namespace) -> int:
    """The whole run into its own ``png/`` and ``movie.mp4``; a part of it (``--frames``) or any
    render elsewhere into ``--out``, a folder of its own."""
    from warpsph.config import Render
    from warpsph.io.export import checked_run_frames
    from warpsph.reader import run_scene_file, validate
    from warpsph.render import render_frames

    run = resolve(Path(args.run_dir), None, "render")
    scene = run_scene_file(run)
    options = (scene.output.render or Render()).model_dump(mode="json")
    given = (("size", args.size), ("fps", args.fps), ("color", args.color), ("style", args.style))
    options.update({k: v for k, v in given if v})
    options = validate(Render, options, "render")
    loaders = checked_run_frames(run)
    frames = list(enumerate(loaders))[args.frames or slice(None)]
    if not frames:
        raise ConfigError(f"render --frames: none of the {len(loaders)} frames is in the range; give A:B within it")
    if args.out is None and len(frames) != len(loaders):
        raise ConfigError(
            f"render --frames: {len(frames)} of {len(loaders)} frames; the run's png/ and movie.mp4 are for the "
            "whole run, so pass --out DIR for a part"
        )
    record = {"frames": [k for k, _ in frames]}
    with derived_output(run, args.out, args.overwrite, "render", "render.json", record) as target:
        result = render_frames(target, scene, frames, options, progress=not args.quiet)
    print(f"rendered {result['png']} frames to {target / 'png'}" + (f" and {result['mp4']}" if "mp4" in result else ""))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """The run's probes into its own ``plots/``, or into ``--out``, a folder of its own."""
    from warpsph.plot import plot_probes
    from warpsph.reader import run_scene_file

    run = resolve(Path(args.run_dir), None, "plot")
    scene = run_scene_file(run)
    if not scene.probes:
        raise ConfigError(f"plot: {run} has no probes (its scene has no probes: list); add them and run it again")
    with derived_output(run, args.out, args.overwrite, "plot", "plot.json", {}) as target:
        written = plot_probes(run, target if target != run else run / "plots", scene.probes)
    print(f"plotted {len(written)} probes to {written[0].parent}")
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    if args.kind == "stability":
        from warpsph.studies.stability import run_map, run_suite

        path = Path(args.study or "configs/stress/suite.yaml")
        workers = args.workers if args.workers > 1 or args.dask else 2
        if args.map:
            run_map(path, Path(args.out), [20.0, 60.0, 200.0], [0.5, 1.0, 2.0, 4.0, 8.0], workers, args.dask,
                    mode_of(args))  # fmt: skip
            return 0
        rows = run_suite(path, Path(args.out), workers, args.dask, mode_of(args))
        failed = [r["case"] for r in rows if r["outcome"] != r["expected"]]
        print(f"{len(rows) - len(failed)}/{len(rows)} cases ended as expected" + (f"; not: {failed}" if failed else ""))
        return 1 if failed else 0
    from warpsph.studies.accuracy import run_study

    if args.study is None:
        raise ConfigError("study accuracy: give the study file, e.g. configs/studies/hydrostatic_resolution.yaml")
    rows = run_study(Path(args.study), Path(args.out), not args.quiet, args.workers, args.dask, mode_of(args))
    for r in rows:
        print(f"{r['run']}: {r['particles']} particles, {r['wall_time_s']:.1f} s, {r['metric']} = {r['error']:.4g}")
    return 0


def worker_devices(args: argparse.Namespace) -> list[str | None]:
    """One device per worker: ``--devices`` as given (a GPU may be named twice to share it), or with
    ``--gpus`` one visible GPU per worker, which must not outnumber the GPUs."""
    from warpsph.batch import gpu_devices

    if args.devices:
        return [d.strip() for d in args.devices.split(",")]
    if not args.gpus:  # the CPU here; on a cluster each worker's scene device (its visible GPU, if any)
        return [None] if args.scheduler else ["cpu"]
    gpus = gpu_devices()
    if not gpus:
        raise ConfigError("--gpus: no GPU is visible here; leave it out to run on the CPU")
    if args.workers > len(gpus):
        raise ConfigError(
            f"--workers {args.workers} with --gpus: only {len(gpus)} GPU(s) ({', '.join(gpus)}); use at most "
            f"{len(gpus)} workers, or share GPUs on purpose with --devices {','.join(gpus * 2)}"
        )
    return gpus


def cmd_batch(args: argparse.Namespace) -> int:
    from warpsph.batch import expand, run_batch

    path = Path(args.sweep)
    if args.dry_run:
        sweep, runs = expand(path)
        for run in runs:
            print(f"{Path(args.out) / sweep.name / run['id']}: {run['params']}")
        return 0
    devices = worker_devices(args)
    rows = run_batch(path, Path(args.out), args.workers, args.dask, args.scheduler, args.resume, devices,
                     progress=not args.quiet, overwrite=args.overwrite)  # fmt: skip
    bad = [r["run"] for r in rows if r["status"] != "completed"]
    print(f"{len(rows) - len(bad)}/{len(rows)} runs completed" + (f"; not: {bad}" if bad else ""))
    return 0


def positive(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number from 1 to 1024")
    return int(text)


def cmd_schema(args: argparse.Namespace) -> int:
    if args.markdown:
        from warpsph.scene_format import scene_reference

        print(scene_reference(), end="")
    else:
        print(json.dumps(scene_schema(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    top = Parser(prog="warpsph", description="SPH fluids as NVIDIA Warp kernels.")
    top.add_argument("--version", action="version", version=f"warpsph {warpsph.__version__}")
    sub = top.add_subparsers(dest="command", required=True)

    def run_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", help="scene YAML file (with --resume: a run folder)")
        p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scene key, e.g. time.cfl=0.3")
        p.add_argument("--end-time", type=finite, help="simulated seconds (overrides time.end_time)")
        p.add_argument("--device", help="auto, cpu or cuda:N (overrides device)")
        p.add_argument("--out", help="run folder (default: <output.directory>/<name>)")
        again = p.add_mutually_exclusive_group()
        again.add_argument("--overwrite", action="store_true", help="replace the run the folder holds, whole")
        again.add_argument(
            "--resume",
            action="store_true",
            help="continue the run in --out (or CONFIG, a run folder) from its newest checkpoint; --end-time extends",
        )
        p.add_argument(
            "--low-disk-ok", action="store_true", help="warn instead of refusing when the outputs may not fit the disk"
        )

    run = sub.add_parser("run", help="simulate a scene and write its frames")
    run_args(run)
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    validate = sub.add_parser("validate", help="the preflight of run: every check it makes before its first step")
    run_args(validate)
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
    render.add_argument("--fps", type=finite, help="movie frame rate (default the run's fps)")
    render.add_argument("--frames", type=parse_frames, help="A:B, frame indices to render (B excluded; needs --out)")
    render.add_argument("--out", help="folder for the pictures (default: the run's png/ and movie.mp4, whole run only)")
    render.add_argument("--overwrite", action="store_true", help="replace an earlier render in --out")
    render.add_argument("--color", choices=("velocity", "position", "speed", "density", "pressure"))
    render.add_argument("--style", choices=("particles", "surface"), help="spheres, or the reconstructed surface")
    render.add_argument("--quiet", action="store_true", help="no progress bar")
    render.set_defaults(func=cmd_render)

    plot = sub.add_parser("plot", help="draw a run's probes against time, a PNG a probe")
    plot.add_argument("run_dir", help="folder a run wrote")
    plot.add_argument("--out", help="folder for the plots (default: the run's plots/)")
    plot.add_argument("--overwrite", action="store_true", help="replace earlier plots in --out")
    plot.set_defaults(func=cmd_plot)

    study = sub.add_parser("study", help="accuracy studies: error against run time")
    study.add_argument("kind", choices=("accuracy", "stability"))
    study.add_argument("study", nargs="?", help="study YAML (configs/studies/, or configs/stress/suite.yaml)")
    study.add_argument("--map", action="store_true", help="stability: sound speed × time-step map")
    study.add_argument("--workers", type=positive, default=1, help="runs at once (process pool or dask; stability: 2)")
    study.add_argument("--dask", action="store_true", help="on a dask LocalCluster of --workers")
    study.add_argument("--out", default="outputs/studies", help="root of the study's folder")
    again = study.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="keep the runs already completed, run the rest")
    again.add_argument("--overwrite", action="store_true", help="replace an earlier study of the same name, whole")
    study.add_argument("--quiet", action="store_true")
    study.set_defaults(func=cmd_study)

    batch = sub.add_parser("batch", help="run a sweep: in-process, a process pool, or dask.distributed")
    batch.add_argument("sweep", help="sweep YAML file (configs/sweeps/)")
    batch.add_argument("--out", default="outputs", help="root of the sweep's folder")
    batch.add_argument("--dry-run", action="store_true", help="list the runs and stop")
    batch.add_argument("--workers", type=positive, default=1, help="process-pool (or dask) workers")
    batch.add_argument("--dask", action="store_true", help="start a dask LocalCluster of --workers processes")
    batch.add_argument("--scheduler", help="tcp://HOST:PORT of a running dask scheduler")
    again = batch.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="skip runs whose manifest says completed")
    again.add_argument("--overwrite", action="store_true", help="replace an earlier sweep of the same name, whole")
    batch.add_argument("--gpus", action="store_true", help="pin each worker to its own GPU (default: CPU)")
    batch.add_argument("--devices", help="comma-separated device per worker, e.g. cuda:0,cuda:1 (repeat to share)")
    batch.add_argument("--quiet", action="store_true")
    batch.set_defaults(func=cmd_batch)
    schema = sub.add_parser("schema", help="print the JSON Schema of scene files (or its Markdown reference)")
    schema.add_argument("--markdown", action="store_true", help="the reference of docs/scene-format.md instead")
    schema.set_defaults(func=cmd_schema)
    return top


def main(argv: list[str] | None = None) -> int:
    return run(parser(), argv)


def one_line(text: str) -> str:
    """``text`` with its line breaks and other control characters written as escapes."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def run(top: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse and dispatch; bad input → one line on stderr and exit 2, divergence → exit 3."""
    try:
        args = top.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) and usage errors (2, one line already printed)
        return int(exc.code or 0)
    try:
        if args.command in ("run", "render", "export", "study", "batch"):
            from warpsph.batch import interrupt_on_sigterm
            from warpsph.device import init_warp

            interrupt_on_sigterm()  # kill (a scheduler's time limit) stops a run as Ctrl-C does

            init_warp()
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # the file system refused a read or a write the checks could not foresee
        where = exc.filename or "a file"
        print(f"error: {where}: cannot read or write it ({exc.strerror or exc}); check the path", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        print(f"diverged: {exc.criterion}: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_DIVERGED
    except KeyboardInterrupt as exc:
        print(f"interrupted: {one_line(str(exc)) or 'before the first frame was written'}", file=sys.stderr)
        # what was running has stopped and said so: a later SIGINT (a second Ctrl-C) that reaches the
        # process as it shuts down, once Python has put SIGINT back to its default, would kill it by
        # the signal instead of this exit code (seen once in a local run of the batch Ctrl-C test: −2, not
        # 130); ignored from the interpreter's exit on (an in-process caller keeps its handler)
        atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
