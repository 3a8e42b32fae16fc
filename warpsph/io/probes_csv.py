"""``probes.csv`` in a run folder: a ``time`` column (s), then one column per probe column (SI
units), a row per sample; a probe not due in a row leaves its cell empty. Rows are appended whole
and flushed (not fsynced: the simulating thread writes them) as each frame is output, so an
interrupted run leaves every row before its last frame readable; a resumed run first cuts the file
back to the rows its checkpoint had seen."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from warpsph.errors import ConfigError

NAME = "probes.csv"


def _cell(value: float) -> str:
    return "" if math.isnan(value) else f"{value:.7g}"


class ProbeLog:
    """The open ``probes.csv`` of a run: ``rows`` rows written."""

    def __init__(self, run_dir: Path, columns: list[str], rows: int = 0):
        """A new file with its header, or (``rows`` > 0, a resume) the file cut back to its first
        ``rows`` rows."""
        self.path, self.rows = run_dir / NAME, rows
        header = ",".join(["time", *columns]) + "\n"
        if rows == 0:
            with open(self.path, "w", encoding="utf-8") as f:
                f.write(header)
        else:
            with open(self.path, "rb") as f:
                lines = f.read().split(b"\n")
            if lines[0].decode("utf-8", "replace") + "\n" != header or len(lines) < rows + 1:
                raise ConfigError(f"{self.path}: not the probes this run wrote (header or rows); rerun it --overwrite")
            with open(self.path, "wb") as f:
                f.write(b"\n".join(lines[: rows + 1]) + b"\n")
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed by close)

    def append(self, times: np.ndarray, values: np.ndarray) -> None:
        """Rows at ``times`` (s) of ``values`` (one column a probe column), written and flushed."""
        if len(times) == 0:
            return
        text = "".join(f"{t:.9g}," + ",".join(_cell(float(v)) for v in row) + "\n" for t, row in zip(times, values))
        self._file.write(text)
        self._file.flush()  # on disk for a reader, or a killed run, at once (no fsync on the solver's thread)
        self.rows += len(times)

    def close(self) -> None:
        self._file.close()


def read_probes(run_dir: Path) -> tuple[list[str], np.ndarray]:
    """The columns (``time`` first) and values (rows, columns; NaN for empty cells) of a run's probes."""
    path = run_dir / NAME
    if not path.is_file():
        raise ConfigError(f"{run_dir}: no {NAME}; the scene has no probes (add a probes: list and run it)")
    lines = path.read_text(encoding="utf-8").splitlines()
    columns = lines[0].split(",")
    try:
        rows = [[float(c) if c else math.nan for c in line.split(",")] for line in lines[1:]]
    except ValueError as exc:
        raise ConfigError(f"{path}: a cell is not a number ({exc}); the file is damaged") from None
    if any(len(r) != len(columns) for r in rows):
        raise ConfigError(f"{path}: a row has not {len(columns)} cells; the file is damaged")
    return columns, np.array(rows, dtype=float).reshape(len(rows), len(columns))
