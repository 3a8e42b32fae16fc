"""Every stress case of configs/stress/suite.yaml ends as it says: completes, diverges with the
named criterion, or is rejected; and no file a diverged run wrote holds NaN or Inf."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from warpsph.io.export import read_run_frames, stored_formats
from warpsph.reader import load_scene
from warpsph.run import build_solver
from warpsph.studies.stability import run_suite

ROOT = Path(__file__).parents[1]
SUITE = ROOT / "configs" / "stress" / "suite.yaml"


def test_every_stress_case_ends_as_expected(tmp_path):
    rows = run_suite(SUITE, tmp_path)
    assert [r["case"] for r in rows if r["outcome"] != r["expected"]] == []
    assert sum(r["wall_time_s"] for r in rows) < 20 * 60
    with open(tmp_path / "stability" / "stability.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows) and set(table[0]) >= {"case", "expected", "outcome", "exit_code", "criterion"}
    for row in rows:
        run = tmp_path / "stability" / row["case"]
        if row["outcome"].startswith("diverges"):
            for frame in read_run_frames(run) if stored_formats(run) else []:  # a cfl stop can precede frame 0
                assert all(np.isfinite(v).all() for k, v in frame.items() if k != "time")
        if row["outcome"] == "rejected":
            assert not run.exists()  # nothing half-written


@pytest.mark.parametrize("dt", [0.0061061, 0.0122122])
def test_steps_count_each_substep_once_when_a_chunk_is_redone(dt):
    """A fixed step 4× and 8× DFSPH's flow limit makes the lists go stale inside a chunk, which is
    then redone; its requested substeps, not those that ran before the frame's end, were once taken
    off the count, and the stability map's manifests said -6 and -13 steps."""
    overrides = ["device=cpu", "physics.solver=dfsph", f"time.dt={dt}", "time.end_time=0.05", "monitor.max_courant=1e9"]
    solver = build_solver(load_scene(ROOT / "configs" / "stress" / "base.yaml", overrides))
    for frame_end in (0.02, 0.04, 0.05):
        solver.advance_to(frame_end)
    fewest = math.ceil(0.05 / dt)
    assert fewest <= solver.steps <= fewest + 3  # a frame's end may split one step in two
