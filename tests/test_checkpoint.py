"""Issue 16: checkpoints and resume. A run killed (SIGKILL) after a checkpoint and resumed ends in
the same particle state as an uninterrupted run, bit for bit on the CPU; a finished run extends;
bad checkpoints are refused with one line."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from warpsph import paths
from warpsph.cli import main
from warpsph.errors import ConfigError

ROOT = Path(__file__).parents[1]
SCENE = f"""
extends: {ROOT / "configs" / "dam_break.yaml"}
name: ck
device: cpu
particles: {{spacing: 0.005715}}
fluid_blocks: [{{min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}}]
container: {{type: box, min: [0, 0, 0], max: [0.4, 0.17145, 0.017145]}}
time: {{end_time: 0.1, fps: 50}}
output: {{formats: [npz, vtu, usd], fields: [velocity, density], checkpoint: {{every_frames: 2, keep: 2}}}}
"""


@pytest.fixture
def scene(tmp_path) -> Path:
    path = tmp_path / "ck.yaml"
    path.write_text(SCENE)
    return path


def last_frame(run: Path) -> tuple[float, np.ndarray, np.ndarray]:
    with np.load(sorted((run / "frames").glob("frame_*.npz"))[-1]) as f:
        order = np.argsort(f["id"])
        return float(f["time"]), f["position"][order], f["velocity"][order]


def stage_frames(run: Path) -> list[str]:
    from pxr import Usd

    stage = Usd.Stage.Open(str(run / "fluid.usdc"))
    clips = Usd.ClipsAPI(stage.GetPrimAtPath("/World/Fluid")).GetClipAssetPaths()
    return [a.path for a in clips]


def test_killed_run_resumes_to_the_same_state_bit_for_bit(scene, tmp_path):
    full, killed = tmp_path / "full", tmp_path / "killed"
    assert main(["run", str(scene), "--out", str(full), "--quiet"]) == 0
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "warpsph.cli", "run", str(scene), "--out", str(killed), "--quiet"]
    process = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (killed / "checkpoints" / "checkpoint_00002.npz").exists() and process.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    # its writer process goes on writing the frames it was sent, and holds the folder's lock until then
    deadline = time.monotonic() + 120
    while True:
        try:
            paths.lock(killed, "test").release()
            break
        except ConfigError:
            assert time.monotonic() < deadline
            time.sleep(0.05)
    assert main(["run", "--resume", str(killed), "--quiet"]) == 0
    t_full, x_full, v_full = last_frame(full)
    t_res, x_res, v_res = last_frame(killed)
    assert t_full == t_res == pytest.approx(0.1)
    assert np.array_equal(x_full, x_res) and np.array_equal(v_full, v_res)
    pvd = (killed / "fluid.pvd").read_text()
    assert [pvd.count(f"frame_{i:05d}.vtu") for i in range(6)] == [1] * 6  # every frame once
    assert stage_frames(killed) == [f"./usd/frame_{i:05d}.usdc" for i in range(6)]


def test_a_completed_run_extends_with_frames_whose_times_continue(scene, tmp_path):
    run = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(run), "--quiet", "--end-time", "0.06"]) == 0
    assert main(["run", "--resume", str(run), "--quiet", "--end-time", "0.1"]) == 0
    times = [float(np.load(p)["time"]) for p in sorted((run / "frames").glob("frame_*.npz"))]
    assert times == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08, 0.1])
    assert stage_frames(run) == [f"./usd/frame_{i:05d}.usdc" for i in range(6)]
    import json

    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["frames"] == 6 and manifest["resumed_from_frame"] == 3


@pytest.mark.parametrize("damage", ["truncated", "corrupted", "foreign"])
def test_bad_checkpoints_are_refused_with_one_line(scene, tmp_path, capsys, damage):
    run = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(run), "--quiet", "--end-time", "0.04"]) == 0
    newest = sorted((run / "checkpoints").glob("*.npz"))[-1]
    data = newest.read_bytes()
    if damage == "truncated":
        newest.write_bytes(data[: len(data) // 2])
    elif damage == "corrupted":
        newest.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
    else:  # the resolved scene of another run beside it
        resolved = run / "scene.resolved.yaml"
        resolved.write_text(resolved.read_text().replace("spacing: 0.005715", "spacing: 0.006"))
    capsys.readouterr()
    assert main(["run", "--resume", str(run), "--quiet", "--end-time", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and newest.name in err
    assert ("another scene" if damage == "foreign" else "corrupted") in err


def test_a_batch_resumes_an_unfinished_run_from_its_checkpoint(scene, tmp_path):
    """An unfinished run (here: stopped at 0.06 s of 0.1 s) goes on from its checkpoint."""
    from warpsph.batch import run_one
    from warpsph.reader import load_scene

    run = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(run), "--quiet", "--end-time", "0.06"]) == 0
    spec = {"id": "ck", "params": {}, "scene": load_scene(scene).model_dump(mode="json"), "out": str(run),
            "device": "cpu", "resume": True}  # fmt: skip
    record = run_one(spec)
    assert record["status"] == "completed"
    import json

    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["resumed_from_frame"] == 3 and manifest["frames"] == 6
