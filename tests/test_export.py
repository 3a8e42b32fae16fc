"""USD and VTU output, read back by pxr, pyvista and VTK; interrupted and unwritable runs."""

import errno
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from warpsph.cli import main
from warpsph.errors import OutputError
from warpsph.io.export import export_run, read_run_frames
from warpsph.reader import load_scene
from warpsph.run import run_scene

ROOT = Path(__file__).parents[1]
CONFIG = ROOT / "configs" / "dam_break.yaml"
COARSE = [
    "device=cpu",
    "particles.spacing=0.0057150",
    "fluid_blocks.0.max=[0.05715, 0.1143, 0.028575]",
    "container.max=[0.4, 0.17145, 0.028575]",
]


def coarse_scene(*extra):
    return load_scene(CONFIG, COARSE + list(extra))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    scene = coarse_scene("time.end_time=0.05", "time.fps=60", "output.formats=[usd, vtu, npz]")
    out = tmp_path_factory.mktemp("export")
    run_scene(scene, out, progress=False)
    return scene, out


def test_usd_positions_and_colours_equal_the_simulated_frames(run_dir):
    from pxr import Usd, UsdGeom

    scene, out = run_dir
    truth = read_run_frames(out)  # npz, written from the same arrays
    stage = Usd.Stage.Open(str(out / "fluid.usdc"))
    prim = stage.GetPrimAtPath("/World/Fluid")
    assert prim.IsA(UsdGeom.PointInstancer)
    codes = prim.GetAttribute("positions").GetTimeSamples()
    assert codes == list(range(len(truth))) == [0.0, 1.0, 2.0, 3.0]
    for code, frame in zip(codes, truth):
        np.testing.assert_array_equal(np.array(prim.GetAttribute("positions").Get(code)), frame["position"])
        np.testing.assert_array_equal(np.array(prim.GetAttribute("primvars:displayColor").Get(code)), frame["color"])
        np.testing.assert_array_equal(np.array(prim.GetAttribute("velocities").Get(code)), frame["velocity"])
        np.testing.assert_array_equal(np.array(prim.GetAttribute("ids").Get(code)), frame["id"])
        assert prim.GetAttribute("warpsph:time").Get(code) == pytest.approx(float(frame["time"]))
    assert UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor").GetInterpolation() == UsdGeom.Tokens.vertex
    # density and pressure were asked for, speed was not
    assert prim.HasAttribute("primvars:density") and not prim.HasAttribute("primvars:speed")
    proto = stage.GetPrimAtPath("/World/Fluid/Prototypes/Particle")
    assert proto.GetAttribute("radius").Get() == pytest.approx(scene.particles.spacing / 2)
    assert stage.GetPrimAtPath("/World/Container").IsA(UsdGeom.Mesh)


def test_usd_stage_metadata_and_validators(run_dir):
    from pxr import Usd, UsdGeom, UsdValidation

    scene, out = run_dir
    stage = Usd.Stage.Open(str(out / "fluid.usdc"))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == scene.time.fps
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, 3.0)
    registry = UsdValidation.ValidationRegistry()
    validators = registry.GetOrLoadAllValidators()
    assert len(validators) > 10
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    assert [e.GetMessage() for e in errors if e.GetType() == UsdValidation.ValidationErrorType.Error] == []


def test_vtu_series_reads_back_with_pyvista_and_vtk(run_dir):
    import pyvista as pv
    import vtk

    scene, out = run_dir
    truth = read_run_frames(out)
    reader = pv.get_reader(str(out / "fluid.pvd"))
    np.testing.assert_allclose(reader.time_values, [float(f["time"]) for f in truth])
    for frame in truth:
        reader.set_active_time_value(float(frame["time"]))
        mesh = reader.read()[0]
        assert mesh.n_points == len(frame["position"]) and mesh.n_cells == len(frame["position"])
        np.testing.assert_allclose(mesh.points, frame["position"])
        np.testing.assert_allclose(mesh.point_data["pressure"], frame["pressure"])
        assert set(mesh.point_data.keys()) == {"id", "velocity", "density", "pressure", "color"}
    xml = vtk.vtkXMLUnstructuredGridReader()
    xml.SetFileName(str(out / "vtu" / "frame_00003.vtu"))
    xml.Update()
    grid = xml.GetOutput()
    assert grid.GetNumberOfPoints() == len(truth[3]["position"])
    assert grid.GetPointData().GetArray("velocity").GetNumberOfComponents() == 3
    assert pv.read(out / "container.vtu").n_cells == 12  # a closed box: 6 faces of 2 triangles


def test_export_command_rewrites_either_format(run_dir, tmp_path):
    _, out = run_dir
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "vtu")
    (copy / "fluid.pvd").unlink()
    shutil.rmtree(copy / "frames")  # only USD is left to read from
    assert export_run(copy, "vtu") == 4
    again = read_run_frames(copy)
    np.testing.assert_allclose(again[2]["position"], read_run_frames(out)[2]["position"])
    assert main(["export", str(copy), "--to", "usd"]) == 0


def test_only_requested_fields_are_written(tmp_path):
    scene = coarse_scene("time.end_time=0.02", "output.fields=[speed]", "output.usd.geometry=points")
    run_scene(scene, tmp_path, progress=False)
    frame = read_run_frames(tmp_path)[-1]
    assert set(frame) == {"time", "position", "id", "speed"}
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(tmp_path / "fluid.usdc"))
    prim = stage.GetPrimAtPath("/World/Fluid")
    assert prim.IsA(UsdGeom.Points) and not prim.GetAttribute("primvars:displayColor").HasAuthoredValue()
    assert prim.GetAttribute("primvars:speed").HasAuthoredValue()


def test_killed_run_leaves_readable_usd_and_pvd(tmp_path):
    from pxr import Usd

    out = tmp_path / "run"
    args = [sys.executable, "-m", "warpsph.cli", "run", str(CONFIG), "--out", str(out), "--quiet"]
    args += [x for o in COARSE + ["time.fps=200", "time.end_time=1.0"] for x in ("--set", o)]
    proc = subprocess.Popen(args, env={**os.environ, "PYTHONPATH": str(ROOT)}, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while len(list((out / "usd").glob("frame_*.usdc"))) < 3 and time.time() < deadline:
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "manifest.json").exists()  # it really died mid-run
    stage = Usd.Stage.Open(str(out / "fluid.usdc"))
    codes = stage.GetPrimAtPath("/World/Fluid").GetAttribute("positions").GetTimeSamples()
    assert len(codes) >= 2
    for code in codes:
        assert len(stage.GetPrimAtPath("/World/Fluid").GetAttribute("positions").Get(code)) == 1000
    frames = read_run_frames(out, exclude="usd")
    assert len(frames) >= 2 and all(len(f["position"]) == 1000 for f in frames)


def test_unwritable_output_directory_is_exit_2(tmp_path, capsys):
    target = tmp_path / "not-a-dir"
    target.write_text("a file where the run directory should go")
    code = main(["run", str(CONFIG), "--out", str(target / "run"), "--end-time", "0.01"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot write into" in err[0]


def test_disk_full_while_writing_is_exit_2(tmp_path, monkeypatch, capsys):
    """Sink threads in this process, so that the fault can be injected; the writer process meets a
    really full file system in the next test."""
    from warpsph import run
    from warpsph.io import frames
    from warpsph.io.sinks import make_sinks
    from warpsph.io.writer import NoWriter, SinkThreads

    class ThreadWriter(NoWriter):
        def __init__(self, scene, holds=()):
            self.scene = scene

        def open(self, out_dir, done=()):
            self.threads = SinkThreads(make_sinks(self.scene, out_dir, done))

        def submit(self, index, time_s, fields):
            self.threads.submit(index, time_s, fields)

        def close(self):
            self.threads.close()

    def full(self, index, time, fields):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.folder / f"frame_{index:05d}.npz"))

    monkeypatch.setattr(frames.NpzSink, "write", full)
    monkeypatch.setattr(run, "open_writer", ThreadWriter)
    args = ["run", str(CONFIG), "--out", str(tmp_path / "run"), "--end-time", "0.02", "--quiet"]
    code = main(args + ["--set", "output.formats=[npz]"] + [x for o in COARSE for x in ("--set", o)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "No space left on device" in err[0], err
    with pytest.raises(OutputError):
        run_scene(coarse_scene("output.formats=[npz]", "time.end_time=0.02"), tmp_path / "again", progress=False)


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs util-linux unshare")
def test_really_full_filesystem_is_exit_2(tmp_path):
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    # --low-disk-ok: the estimate before the run would refuse it; this is the disk filling mid-run
    cli = [sys.executable, "-m", "warpsph.cli", "run", str(CONFIG), "--out", f"{mnt}/run", "--quiet", "--low-disk-ok"]
    cli += [x for o in COARSE + ["time.end_time=0.05"] for x in ("--set", o)]
    script = f"mount -t tmpfs -o size=48k tmpfs {mnt} || exit 77; exec {shlex.join(cli)}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(["unshare", "-m", "sh", "-c", script], env=env, capture_output=True, text=True)
    if result.returncode == 77 or "unshare failed" in result.stderr:
        pytest.skip("cannot mount a small tmpfs here")
    lines = [line for line in result.stderr.splitlines() if line.startswith("error")]
    assert result.returncode == 2 and len(lines) == 1 and "No space left on device" in lines[0], result.stderr


def test_files_get_the_mode_a_plain_open_would_give(tmp_path):
    from warpsph.atomic import _UMASK, atomic_write_bytes

    atomic_write_bytes(tmp_path / "f.bin", b"x")
    assert (tmp_path / "f.bin").stat().st_mode & 0o777 == 0o666 & ~_UMASK


def test_a_run_that_starts_with_no_particles_writes_every_format(tmp_path):
    from warpsph.reader import scene_from_dict

    scene = scene_from_dict(
        {
            "name": "pour",
            "device": "cpu",
            "particles": {"spacing": 0.004},
            "emitters": [
                {"position": [0, 0.1, 0], "flow_rate": 2.0e-4, "speed": 1.0, "start_time": 0.02, "end_time": 0.06}
            ],
            "time": {"end_time": 0.06, "fps": 50},
            "output": {"formats": ["npz", "vtu", "usd"]},
        }
    )
    from warpsph.io.frames import npz_frames
    from warpsph.io.usd import usd_frames
    from warpsph.io.vtk import vtu_frames

    run = tmp_path / "run"
    manifest = run_scene(scene, run, progress=False)
    assert manifest["status"] == "completed" and manifest["frames"] == 4
    for frames in (npz_frames(run), vtu_frames(run), usd_frames(run / "fluid.usdc")):
        counts = [len(load()["position"]) for load in frames]
        assert len(counts) == 4 and counts[0] == 0 and counts[-1] > 0, counts


def writer_frames(count: int, particles: int = 1000) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(3)
    return [
        {"position": rng.random((particles, 3), dtype=np.float32), "id": np.arange(particles, dtype=np.int64)}
        for _ in range(count)
    ]


@pytest.mark.parametrize("buffer_bytes", [1, 2**30])
def test_writer_process_buffers_frames_up_to_its_byte_budget(tmp_path, buffer_bytes):
    """With a budget larger than every frame together, submit never waits for the writer process
    (here: not yet reading at all, as while it imports its libraries); with a budget smaller than one
    frame, frames still go one at a time. Either way every frame arrives, in order."""
    import threading

    from warpsph.io.frames import npz_frames
    from warpsph.io.writer import WriterProcess

    frames = writer_frames(6)
    writer = WriterProcess(coarse_scene("output.formats=[npz]"), buffer_bytes=buffer_bytes)
    submitting = threading.Thread(target=lambda: [writer.submit(i, 0.1 * i, f) for i, f in enumerate(frames)])
    submitting.start()
    submitting.join(timeout=2 if buffer_bytes == 1 else 30)  # waiting, or done
    assert submitting.is_alive() == (buffer_bytes == 1)  # the sender has not started: only a budget waits
    writer.open(tmp_path)
    submitting.join()
    writer.close()
    written = [load() for load in npz_frames(tmp_path)]
    assert [float(f["time"]) for f in written] == pytest.approx([0.1 * i for i in range(6)])
    for got, sent in zip(written, frames, strict=True):
        np.testing.assert_array_equal(got["position"], sent["position"])


def test_uncompressed_vtu_frames_read_back_like_compressed_ones(tmp_path):
    import pyvista as pv

    runs = {}
    for compression in ("zlib", "none"):
        scene = coarse_scene("time.end_time=0.02", "time.fps=100", f"output.vtu.compression={compression}")
        run_scene(scene, tmp_path / compression, progress=False)
        runs[compression] = tmp_path / compression / "vtu" / "frame_00002.vtu"
    assert b'compressor="vtkZLibDataCompressor"' in runs["zlib"].read_bytes()[:400]
    assert b"compressor" not in runs["none"].read_bytes()[:400]
    packed, plain = (pv.read(runs[c]) for c in ("zlib", "none"))
    assert plain.n_points == packed.n_points > 0 and plain.n_cells == plain.n_points
    for name in ("id", "velocity", "color"):
        np.testing.assert_array_equal(plain.point_data[name], packed.point_data[name])
    np.testing.assert_array_equal(plain.points, packed.points)
