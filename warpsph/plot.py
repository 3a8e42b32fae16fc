"""``warpsph plot RUN_DIR``: a run's probes against time, a PNG a probe (a velocity's or a force's
components on one), drawn off-screen with matplotlib."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from warpsph.atomic import atomic_path
from warpsph.io.probes_csv import read_probes

UNITS = {"pressure": "Pa", "elevation": "m", "velocity": "m/s", "force": "N, N·m"}


def plot_probes(run_dir: Path, out_dir: Path, probes: list) -> list[Path]:
    """One PNG a probe of the scene (``probes``, its ``scene.probes``) into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns, rows = read_probes(run_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for probe in probes:
        mine = [k for k, c in enumerate(columns) if c == probe.name or c.startswith(probe.name + "_")]
        figure, axes = plt.subplots(figsize=(7, 3.5), dpi=100)
        for k in mine:
            sampled = ~np.isnan(rows[:, k])
            axes.plot(rows[sampled, 0], rows[sampled, k], lw=1.0, label=columns[k])
        axes.set_xlabel("t (s)")
        axes.set_ylabel(f"{probe.type} ({UNITS[probe.type]})")
        axes.set_title(f"{probe.name} at {list(probe.position)} m")
        if len(mine) > 1:
            axes.legend(fontsize=8, ncol=len(mine))
        axes.grid(alpha=0.3)
        figure.tight_layout()
        path = out_dir / f"{probe.name}.png"
        with atomic_path(path) as tmp:
            figure.savefig(tmp, format="png")
        plt.close(figure)
        written.append(path)
    return written
