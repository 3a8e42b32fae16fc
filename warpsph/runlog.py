"""``run.log`` in a run folder: a line when the run starts, a line a frame, its warnings and its
outcome, appended across resumes and line-buffered, so that a run whose output goes to a file, or
that is killed, leaves a readable record. Where no terminal shows the progress bar (output
redirected), the same lines go to standard output as they happen."""

from __future__ import annotations

import sys
import time
from pathlib import Path

NAME = "run.log"


class RunLog:
    def __init__(self, run_dir: Path, echo: bool):
        self.echo = echo
        self._file = open(run_dir / NAME, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 (closed by close)

    def line(self, text: str) -> None:
        self._file.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {text}\n")
        if self.echo:
            print(text, file=sys.stdout, flush=True)

    def close(self) -> None:
        self._file.close()


def open_log(run_dir: Path, progress: bool) -> RunLog:
    """The run's log; its lines echoed on standard output when progress is wanted but no terminal
    shows the bar."""
    return RunLog(run_dir, echo=progress and not sys.stdout.isatty())
