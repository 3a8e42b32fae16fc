"""On a GPU: a run stopped after a checkpoint and resumed, and a second uninterrupted run, each against
the uninterrupted run (not CI).

python scripts/gpu-resume-check.py --device cuda:0
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT))

from warpsph.cli import main  # noqa: E402

SCENE = f"""
extends: {ROOT / "configs" / "dam_break.yaml"}
name: resume
time: {{end_time: 0.2, fps: 50}}
output: {{formats: [npz], fields: [velocity], checkpoint: {{every_frames: 5, keep: 2}}}}
"""


def last(run: Path) -> tuple[np.ndarray, np.ndarray]:
    with np.load(sorted((run / "frames").glob("frame_*.npz"))[-1]) as f:
        order = np.argsort(f["id"])
        return f["position"][order], f["velocity"][order]


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cuda:0")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.yaml"
        scene.write_text(SCENE)
        for solver in ("wcsph", "dfsph"):
            full, again, part = (Path(tmp) / f"{kind}-{solver}" for kind in ("full", "again", "part"))
            common = ["--device", args.device, "--quiet", "--set", f"physics.solver={solver}"]
            assert main(["run", str(scene), "--out", str(full), *common]) == 0
            assert main(["run", str(scene), "--out", str(again), *common]) == 0
            assert main(["run", str(scene), "--out", str(part), "--end-time", "0.1", *common]) == 0
            assert main(["run", "--resume", str(part), "--end-time", "0.2", "--device", args.device, "--quiet"]) == 0
            (x0, v0) = last(full)
            for label, run in (("resumed at 0.1 s", part), ("a second uninterrupted run", again)):
                x1, v1 = last(run)
                print(f"{solver}: {label}, at 0.2 s |Δx| max {np.abs(x1 - x0).max():.3g} m, mean "
                      f"{np.abs(x1 - x0).mean():.3g} m; |Δv| max {np.abs(v1 - v0).max():.3g} m/s; bitwise "
                      f"{np.array_equal(x0, x1)}", flush=True)  # fmt: skip
