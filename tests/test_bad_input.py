"""Issue 16: every class of bad input ends in one line naming the key (or the file), the value and
the fix, exit 2, before any process is started or any file written."""

from pathlib import Path

import pytest

import warpsph.run
from warpsph.cli import main

ROOT = Path(__file__).parents[1]
SCENE = (ROOT / "configs" / "dam_break.yaml").read_text()

CASES = {
    # name: (scene file bytes, --set overrides, what the line must name)
    "not-utf8": (SCENE.encode().replace(b"dam_break\n", b"dam_break \xff\xfe\n", 1), [], "not UTF-8"),
    "binary": (b"\x7fELF\x02\x01\x01\x00\x00\x00" + bytes(range(256)), [], "binary"),
    "nan-in-file": (SCENE.replace("gravity: [0.0, -9.81, 0.0]", "gravity: [.nan, -9.81, 0.0]").encode(), [],
                    "physics.gravity.0: nan"),
    "inf-on-command-line": (SCENE.encode(), ["time.end_time=.inf"], "time.end_time: inf"),
    "too-many-particles": (SCENE.encode(), ["particles.spacing=1.0e-6"], "particles.spacing: 1e-06"),
    "emitter-beyond-memory": (
        SCENE.encode(),
        ["emitters=[{position: [0.1, 0.1, 0.007], flow_rate: 1.0e5, speed: 1.0e5, end_time: 1000.0}]"],
        "emitters.0: flow_rate",
    ),
    "frames-beyond-disk": (SCENE.encode(), ["time.fps=1.0e5", "time.end_time=10"], "time.fps: 100000"),
    "frames-shorter-than-the-step": (SCENE.encode(), ["time.dt=1.0e-3", "time.fps=5000"], "time.fps: 5000"),
    "output-outside-root": (SCENE.replace("output:\n", "output:\n  directory: ../../../../tmp/x\n").encode(), [],
                            "output.directory: '../../../../tmp/x' leaves the output root"),
    "output-absolute": (SCENE.encode(), ["output.directory=/tmp/x"], "output.directory: '/tmp/x'"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input_is_one_line_exit_2_nothing_started_nothing_written(case, tmp_path, capsys, monkeypatch):
    data, overrides, expected = CASES[case]
    scene = tmp_path / "scene.yaml"
    scene.write_bytes(data)
    started = []
    monkeypatch.setattr(warpsph.run, "open_writer", lambda *a, **k: started.append(a))  # the writer process
    out = tmp_path / "run"
    args = ["run", str(scene), "--device", "cpu", "--out", str(out), *[f"--set={o}" for o in overrides]]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err
    assert "Traceback" not in err
    assert not started and not out.exists()


def test_low_disk_ok_turns_the_disk_refusal_into_a_warning(tmp_path, monkeypatch):
    from warpsph.preflight import check_disk
    from warpsph.reader import load_scene

    scene = load_scene(ROOT / "configs" / "dam_break.yaml", ["time.fps=1.0e5", "time.end_time=10"])
    line = check_disk(scene, tmp_path / "run", 5000, warn_only=True)
    assert line.startswith("time.fps: 100000")
    assert check_disk(load_scene(ROOT / "configs" / "dam_break.yaml"), tmp_path / "run", 5000) is None


def test_a_gpu_run_is_refused_when_the_host_cannot_sample_its_particles():
    """On a GPU the host still samples the particles (float64 positions and the container test):
    a device with room but a host without it is one line naming the spacing, and on the host; on
    the CPU device both shares come out of the one memory."""
    from warpsph.errors import ConfigError
    from warpsph.preflight import HOST_BYTES, check_memory, estimate
    from warpsph.reader import load_scene

    scene = load_scene(ROOT / "configs" / "dam_break.yaml", ["particles.spacing=0.001"])
    est = estimate(scene)
    host = (est.particles + est.walls) * HOST_BYTES
    with pytest.raises(ConfigError, match=r"^particles.spacing: 0.001 m gives .* bytes on the host"):
        check_memory(scene, 1e15, "cuda:0", host_free_bytes=0.5 * host)
    assert check_memory(scene, 1e15, "cuda:0", host_free_bytes=2 * host) == est
    with pytest.raises(ConfigError, match="bytes on cpu"):
        check_memory(scene, est.device_bytes() + 0.5 * host, "cpu", host_free_bytes=None)
