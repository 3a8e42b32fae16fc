"""The ``warpsph`` command: the library's commands plus the multi-run workflows of ``pipelines/``
(``warpsph study accuracy STUDY.yaml``). The library itself never imports from here."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from warpsph import cli


def cmd_study(args: argparse.Namespace) -> int:
    from pipelines.study_accuracy import run_study

    rows = run_study(Path(args.study), Path(args.out), progress=not args.quiet)
    for r in rows:
        print(f"{r['run']}: {r['particles']} particles, {r['wall_time_s']:.1f} s, {r['metric']} = {r['error']:.4g}")
    return 0


def parser() -> argparse.ArgumentParser:
    top = cli.parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    study = sub.add_parser("study", help="accuracy studies: error against run time")
    study.add_argument("kind", choices=("accuracy",))
    study.add_argument("study", help="study YAML file (configs/studies/)")
    study.add_argument("--out", default="outputs/studies", help="root of the study's folder")
    study.add_argument("--quiet", action="store_true")
    study.set_defaults(func=cmd_study)
    return top


def main(argv: list[str] | None = None) -> int:
    return cli.run(parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
