"""The state of every gallery scene after its first 0.02 s on the CPU, as one digest a scene, so that
a change meant to leave results alone (a refactor) is checked to leave them alone bit for bit.

``python -m tests.scene_digest`` records the digests of the code as it is into
``tests/data/scene_digests.json``; do it only where results are meant to change, and say why in the
commit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
RECORD = ROOT / "tests" / "data" / "scene_digests.json"
CONFIGS = sorted((ROOT / "configs").glob("*.yaml"))
FIELDS = ("position", "velocity", "density", "pressure")
SECONDS = 0.02


def scene_state(config: Path):
    """The solver after the scene's first ``SECONDS`` on the CPU (its outputs off)."""
    from warpsph.reader import load_scene
    from warpsph.run import build_solver

    scene = load_scene(config, ["device=cpu", "output.formats=[npz]", "output.render=null"])
    solver = build_solver(scene)
    solver.advance_to(min(SECONDS, scene.time.end_time))
    return solver


def digest(solver) -> str:
    """sha256 of the steps taken and of every particle's fields, rows in id order."""
    order = np.argsort(solver.field("id"), kind="stable")
    sha = hashlib.sha256(str(solver.steps).encode())
    for name in FIELDS:
        sha.update(np.ascontiguousarray(solver.field(name)[order]).tobytes())
    return sha.hexdigest()


def recorded() -> dict[str, str]:
    return json.loads(RECORD.read_text())


if __name__ == "__main__":
    RECORD.write_text(json.dumps({c.stem: digest(scene_state(c)) for c in CONFIGS}, indent=1) + "\n")
    print(f"recorded {len(CONFIGS)} scenes into {RECORD.relative_to(ROOT)}")
