"""The ``warpsph`` command: the library's commands plus the multi-run workflows of ``pipelines/``
(``warpsph study accuracy STUDY.yaml``). The library itself never imports from here."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from warpsph import cli


def cmd_study(args: argparse.Namespace) -> int:
    if args.kind == "stability":
        from pipelines.study_stability import run_map, run_suite

        path = Path(args.study or "configs/stress/suite.yaml")
        if args.map:
            run_map(path, Path(args.out), [20.0, 60.0, 200.0], [0.5, 1.0, 2.0, 4.0, 8.0])
            return 0
        rows = run_suite(path, Path(args.out))
        failed = [r["case"] for r in rows if r["outcome"] != r["expected"]]
        print(f"{len(rows) - len(failed)}/{len(rows)} cases ended as expected" + (f"; not: {failed}" if failed else ""))
        return 1 if failed else 0
    from pipelines.study_accuracy import run_study

    rows = run_study(Path(args.study), Path(args.out), progress=not args.quiet)
    for r in rows:
        print(f"{r['run']}: {r['particles']} particles, {r['wall_time_s']:.1f} s, {r['metric']} = {r['error']:.4g}")
    return 0


def parser() -> argparse.ArgumentParser:
    top = cli.parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    study = sub.add_parser("study", help="accuracy studies: error against run time")
    study.add_argument("kind", choices=("accuracy", "stability"))
    study.add_argument("study", nargs="?", help="study YAML (configs/studies/, or configs/stress/suite.yaml)")
    study.add_argument("--map", action="store_true", help="stability: sound speed × time-step map")
    study.add_argument("--out", default="outputs/studies", help="root of the study's folder")
    study.add_argument("--quiet", action="store_true")
    study.set_defaults(func=cmd_study)
    return top


def main(argv: list[str] | None = None) -> int:
    return cli.run(parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
