"""Command-line contract: bad input → one line naming the key or file, exit code 2, nothing written."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
GOOD = (ROOT / "configs" / "hydrostatic.yaml").read_text()


def warpsph(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "warpsph.cli", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (GOOD.replace("name: hydrostatic", "name: hydrostatic\ncolour: red"), "colour: unknown key"),
        (GOOD.replace("rest_density: 1000.0", "rest_density: heavy"), "physics.rest_density"),
        (GOOD.replace("spacing: 0.01 ", "spacing: -0.01 "), "particles.spacing"),
        (GOOD.replace("  fps: 20", "  fps: [20"), ": line "),
    ],
    ids=["unknown-key", "wrong-type", "negative-spacing", "yaml-syntax"],
)
def test_bad_scene_is_one_line_exit_2_and_writes_nothing(tmp_path, text, expected):
    (tmp_path / "scene.yaml").write_text(text)
    result = warpsph("run", "scene.yaml", cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert expected in lines[0] and "scene.yaml" in lines[0]
    assert not (tmp_path / "outputs").exists()


def test_missing_file_is_reported(tmp_path):
    result = warpsph("validate", "nope.yaml", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip() == "error: nope.yaml: file not found; check the path"


def test_unknown_override_key_is_rejected(tmp_path):
    (tmp_path / "scene.yaml").write_text(GOOD)
    result = warpsph("run", "scene.yaml", "--set", "physics.viscosty=1", cwd=tmp_path)
    assert result.returncode == 2 and "physics.viscosty: unknown key" in result.stderr
    assert not (tmp_path / "outputs").exists()


def test_validate_and_schema(tmp_path):
    (tmp_path / "scene.yaml").write_text(GOOD)
    assert warpsph("validate", "scene.yaml", cwd=tmp_path).returncode == 0
    schema = json.loads(warpsph("schema", cwd=tmp_path).stdout)
    assert schema["additionalProperties"] is False and "particles" in schema["properties"]


def test_run_writes_frames_and_manifest(tmp_path):
    (tmp_path / "scene.yaml").write_text(GOOD)
    result = warpsph(
        "run",
        "scene.yaml",
        "--end-time",
        "0.1",
        "--device",
        "cpu",
        "--set",
        "time.fps=20",
        "--out",
        "run",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["frames"] == 3
    assert manifest["device"] == "CPU" and manifest["particles"] == 600
    for key in ("steps", "simulated_time_s", "wall_time_s", "versions", "phase_wall_time_s", "density_error"):
        assert key in manifest
    assert abs(manifest["simulated_time_s"] - 0.1) < 1e-9
    assert sorted(p.name for p in (tmp_path / "run" / "vtu").iterdir()) == [f"frame_0000{i}.vtu" for i in range(3)]
    assert (tmp_path / "run" / "fluid.usdc").exists() and (tmp_path / "run" / "fluid.pvd").exists()
    assert (tmp_path / "run" / "scene.resolved.yaml").exists()
