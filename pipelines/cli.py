"""The ``warpsph`` command: the library's commands plus the multi-run workflows of ``pipelines/``
(``warpsph study accuracy|stability``, ``warpsph batch``). The library itself never imports from here."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from warpsph import cli
from warpsph.errors import ConfigError


def cmd_study(args: argparse.Namespace) -> int:
    if args.kind == "stability":
        from pipelines.study_stability import run_map, run_suite

        path = Path(args.study or "configs/stress/suite.yaml")
        workers = args.workers if args.workers > 1 or args.dask else 2
        if args.map:
            run_map(path, Path(args.out), [20.0, 60.0, 200.0], [0.5, 1.0, 2.0, 4.0, 8.0], workers, args.dask,
                    cli.mode_of(args))  # fmt: skip
            return 0
        rows = run_suite(path, Path(args.out), workers, args.dask, cli.mode_of(args))
        failed = [r["case"] for r in rows if r["outcome"] != r["expected"]]
        print(f"{len(rows) - len(failed)}/{len(rows)} cases ended as expected" + (f"; not: {failed}" if failed else ""))
        return 1 if failed else 0
    from pipelines.study_accuracy import run_study

    if args.study is None:
        raise ConfigError("study accuracy: give the study file, e.g. configs/studies/hydrostatic_resolution.yaml")
    rows = run_study(Path(args.study), Path(args.out), not args.quiet, args.workers, args.dask, cli.mode_of(args))
    for r in rows:
        print(f"{r['run']}: {r['particles']} particles, {r['wall_time_s']:.1f} s, {r['metric']} = {r['error']:.4g}")
    return 0


def worker_devices(args: argparse.Namespace) -> list[str | None]:
    """One device per worker: ``--devices`` as given (a GPU may be named twice to share it), or with
    ``--gpus`` one visible GPU per worker, which must not outnumber the GPUs."""
    from pipelines.batch import gpu_devices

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
    from pipelines.batch import expand, run_batch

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


def parser() -> argparse.ArgumentParser:
    top = cli.parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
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
    return top


def main(argv: list[str] | None = None) -> int:
    return cli.run(parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
