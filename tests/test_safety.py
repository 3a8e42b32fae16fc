"""Issue 31: nothing a user types can hurt them. One table per mechanism, its cases by class:

- the reader (every input: scene, extends, --set, sweeps, studies, meshes, a run's own files);
- the resolver (every folder written: names, links, earlier runs, locks, sweeps, renders);
- the preflight (``validate`` runs every check ``run`` makes before its first step);
- runs unchanged by being observed (checkpoints, formats, resume, Ctrl-C).

A refusal is exit code 2, one line on stderr naming the key or file, no traceback, nothing written.
"""

import hashlib
import json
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

ROOT = Path(__file__).parents[1]
TANK = (ROOT / "configs" / "hydrostatic.yaml").read_text()
MESH = (ROOT / "configs" / "meshes" / "tank.obj").read_text()
FAST = ["--device", "cpu", "--quiet", "--end-time", "0.02"]


def refused(args: list[str], capsys, says: str) -> str:
    code = main(args)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert says in err, err
    return err


def interruptible() -> None:
    """In a child: Ctrl-C's default, even where the tests run in the background of a shell (whose
    children start with SIGINT ignored, so Python would install no KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def tree(root: Path) -> dict[str, str]:
    """Every file under ``root`` with its SHA-256 (the lock's contents, a pid, left out)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() if p.name != paths.LOCK else ""
        for p in sorted(root.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


# -- the reader -----------------------------------------------------------------------------------------
DEEP_FLOW = "physics: " + "[" * 200 + "]" * 200
DEEP_BLOCK = "".join("  " * k + f"k{k}:\n" for k in range(60))
BOMB = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
)
READER = {
    # class: (scene text, --set overrides, what the line names)
    "size: a very large file": (TANK + "#" * (2 << 20), [], "more than a YAML file may have"),
    "encoding: not UTF-8": (TANK.replace("hydrostatic\n", "hydrostatic \udcff\n", 1), [], "not UTF-8"),
    "nesting: flow lists": (TANK + DEEP_FLOW, [], "nested deeper than 32"),
    "nesting: block mappings": (TANK + DEEP_BLOCK, [], "nested deeper than 32"),
    "nesting: --set": (TANK, ["physics.eos=" + "[" * 100 + "]" * 100], "--set physics.eos: line 1: nested"),
    "aliases: a bomb": (TANK + BOMB, [], "expands to more than 100000 values"),
    "aliases: recursive": (TANK + "loop: &l [*l]\n", [], "refers to the value it is inside"),
    "duplicates: top level": (TANK + "name: other\n", [], "key 'name' is given twice"),
    "duplicates: nested": (TANK.replace("  fps: 20", "  fps: 20\n  fps: 30"), [], "key 'fps' is given twice"),
    "duplicates: in --set": (TANK, ["physics={viscosity: 1, viscosity: 2}"], "key 'viscosity' is given twice"),
    "types: boolean for a number": (TANK, ["physics.viscosity=on"], "physics.viscosity: True is a YAML boolean"),
    "types: plain nan": (TANK, ["physics.gravity=[0, nan, 0]"], "physics.gravity.1: 'nan' is text"),
    "types: quoted number": (TANK, ["time.fps='20'"], "time.fps: '20' is text"),
    "types: list for a number": (TANK, ["time.fps=[20]"], "time.fps"),
    "types: number for a name": (TANK, ["name=12"], "name"),
    "types: a YAML date": (TANK, ["name=2024-01-01"], "is a YAML date"),
    "types: a key that is not a name": (TANK, ["physics={1: 2}"], "key 1 is not a name"),
    "finite: .nan": (TANK, ["physics.gravity=[0, .nan, 0]"], "physics.gravity.1: nan is not a finite number"),
    "finite: .inf": (TANK, ["time.end_time=.inf"], "time.end_time: inf is not a finite number"),
    "float32: 1e300": (TANK, ["physics.gravity=[0, -1.0e300, 0]"], "beyond what float32 holds"),
    "float32: 1e-300 (a step that rounds to 0)": (TANK, ["time.dt=1.0e-300"], "time.dt: 1e-300 is beyond"),
    "range: a negative spacing": (TANK, ["particles.spacing=-0.01"], "particles.spacing: -0.01 is out of range"),
    "range: a step below the floor": (TANK, ["time.max_dt=1.0e-12"], "time.max_dt: 1e-12 is out of range"),
    "range: a negative seed": (TANK, ["seed=-1"], "seed: -1 is out of range"),
    "range: an integer of 400 digits": (TANK, ["seed=1" + "0" * 400], "seed: an integer of 401 digits"),
    "range: a huge integer": (TANK, ["output.checkpoint={every_frames: 100000000000000000000000}"], "every_frames"),
    "names: '..'": (TANK, ["name=.."], "name: '..' is not a name"),
    "ignored: a clamp DFSPH has no use for": (
        TANK,
        ["physics.solver=dfsph", "physics.density=summation", "physics.clamp_negative_pressure=false"],
        "clamp_negative_pressure",
    ),
    "ignored: an open top on a mesh": (
        TANK,
        [f"container={{type: mesh, path: {ROOT}/configs/meshes/tank.obj, open_top: true}}"],
        "container.mesh: open_top: a mesh container",
    ),
    "ignored: DFSPH's settings with WCSPH": (
        TANK,
        ["physics.dfsph={max_iterations: 50}"],
        "physics.dfsph: does nothing",
    ),
    "ignored: a gamma DFSPH has no use for": (
        TANK,
        [
            "physics.solver=dfsph",
            "physics.density=summation",
            "physics.density_diffusion=null",
            "physics.eos={type: tait, gamma: 3.0}",
        ],
        "physics.eos.gamma: does nothing here",
    ),
    "ignored: density diffusion with a summation density": (
        TANK,
        ["physics.density=summation", "fluid_blocks.0.hydrostatic=false", "physics.density_diffusion={delta: 0.1}"],
        "physics.density_diffusion: does nothing here",
    ),
    "ignored: wall friction without walls": (
        TANK,
        ["container=null", "physics.wall_friction=0.1"],
        "physics.wall_friction: does nothing here (the scene has no container)",
    ),
    "ignored: a threshold every particle passes": (
        TANK,
        ["physics.surface_tension={coefficient: 1.0, surface_only: false, surface_threshold: 0.5}"],
        "surface_threshold: does nothing here",
    ),
    "ignored: a boundary model without walls": (
        TANK,
        ["container=null", "physics.boundary=akinci2012"],
        "no container",
    ),
    "pairs: DFSPH with Adami walls": (
        TANK,
        ["physics.solver=dfsph", "physics.density=summation", "physics.boundary=adami2012"],
        "boundary adami2012 does not pair with solver dfsph",
    ),
    "probes: a name twice": (
        TANK,
        ["probes=[{name: a, type: velocity, position: [0, 0, 0]}, {name: a, type: velocity, position: [0, 0, 0]}]"],
        "probes: the name 'a' is given twice",
    ),
    "probes: a column two probes make": (
        TANK,
        ["probes=[{name: a_x, type: pressure, position: [0, 0, 0]}, {name: a, type: velocity, position: [0, 0, 0]}]"],
        "probes.1.name: 'a' makes the column 'a_x', made by probes.0 (a_x) too; rename it",
    ),
    "probes: the times' column": (
        TANK,
        ["probes=[{name: time, type: pressure, position: [0, 0, 0]}]"],
        "probes.0.name: 'time' makes the column 'time', probes.csv's column of the samples' times",
    ),
    "probes: a transducer beyond the container's reach": (
        TANK,
        ["probes=[{name: a, type: pressure, position: [0.0, 30.0, 0.025]}]"],
        "probes.0.position: a at [0.0, 30.0, 0.025] is farther than h = 0.02 m outside the container",
    ),
    "probes: a gauge that never meets the container": (
        TANK,
        ["probes=[{name: g, type: elevation, position: [0.05, -1.0, 0.025], height: 0.5}]"],
        "probes.0.position: g from [0.05, -1.0, 0.025] up 0.5 m is farther than h",
    ),
    "probes: a load's region with none of its target's walls": (
        TANK,
        [
            "probes=[{name: a, type: force, target: walls, position: [0, 0, 0],"
            " region: {min: [0.04, 0.04, 0.01], max: [0.06, 0.06, 0.02]}}]"
        ],  # fmt: skip
        "probes.0.region: holds no wall particle of walls; move or widen it",
    ),
    "probes: a gate that is not there": (
        TANK,
        ["probes=[{name: a, type: force, target: 'gate:3', position: [0, 0, 0]}]"],
        "probes.0.target: gate:3 names no gate",
    ),
    "probes: an obstacle that is not there": (
        TANK,
        ["probes=[{name: a, type: force, target: 'obstacle:0', position: [0, 0, 0]}]"],
        "probes.0.target: obstacle:0 names no obstacle (the scene has 0 obstacles); use walls",
    ),
    "obstacles: thinner than the support": (
        TANK,
        ["obstacles=[{min: [0.03, 0.03, 0.0], max: [0.04, 0.07, 0.05]}]"],
        "obstacles.0: thinner than the support radius",
    ),
    "obstacles: two in one place": (
        TANK,
        [
            "obstacles=[{min: [0.03, 0.03, 0.0], max: [0.07, 0.07, 0.05]},"
            " {min: [0.05, 0.0, 0.0], max: [0.08, 0.04, 0.05]}]"
        ],
        "obstacles.1: overlaps obstacles.0",
    ),
    "blocks: an empty one at its hydrostatic pressure": (
        TANK,
        ["fluid_blocks.0.max=[0.0, 0.12, 0.05]", "fluid_blocks.0.hydrostatic=true"],
        "fluid_blocks.0: from [0.0, 0.0, 0.0] to [0.0, 0.12, 0.05] m holds no particle",
    ),
    "obstacles: outside the container": (
        TANK,
        ["obstacles=[{min: [5.0, 5.0, 5.0], max: [6.0, 6.0, 6.0]}]"],
        "obstacles.0: from [5.0, 5.0, 5.0] to [6.0, 6.0, 6.0] m lies outside the container",
    ),
    "obstacles: in the place of all the fluid": (
        TANK,
        ["obstacles=[{min: [-0.1, -0.1, -0.1], max: [0.2, 0.3, 0.2]}]"],
        "obstacles: they take the place of every particle of the blocks",
    ),
    "obstacles: no container": (
        TANK,
        ["container=null", "obstacles=[{min: [0.03, 0.03, 0.0], max: [0.07, 0.07, 0.05]}]"],
        "obstacles: an obstacle is a wall",
    ),
    "surfaces: a device grid too fine for the container": (
        TANK,
        ["container.max=[1.0, 1.0, 1.0]", "output.surface={method: warp, cell_size: 0.06}"],
        "output.surface.cell_size: a device surface over the container takes",
    ),
    "probes: a load without walls": (
        TANK,
        ["container=null", "probes=[{name: a, type: force, target: walls, position: [0, 0, 0]}]"],
        "a force probe measures walls",
    ),
    "probes: two clocks": (
        TANK,
        ["probes=[{name: a, type: velocity, position: [0, 0, 0], rate: 10, every_substeps: 2}]"],
        "give rate or every_substeps, not both",
    ),
    "probes: a name that is no column": (TANK, ["probes=[{name: 'a b', type: velocity, position: [0, 0, 0]}]"], "name"),
    "names: a separator": (TANK, ["name=a/b"], "name: 'a/b' is not a name"),
    "extends: itself": ("extends: scene.yaml\n" + TANK, [], "extends itself"),
    "extends: not a file name": ("extends: [1]\n" + TANK, [], "is not a file name"),
    "--set: no value": (TANK, ["physics.viscosity"], "expected KEY=VALUE"),
    "--set: an empty key part": (TANK, ["physics..viscosity=1"], "expected KEY=VALUE"),
    "--set: not an index": (TANK, ["fluid_blocks.7.min=[0, 0, 0]"], "not an index"),
}


@pytest.mark.parametrize("case", list(READER), ids=list(READER))
def test_the_reader_refuses_every_class_with_one_line(case, tmp_path, capsys, monkeypatch):
    text, overrides, says = READER[case]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.yaml").write_bytes(text.encode("utf-8", "surrogateescape"))
    before = sorted(tmp_path.iterdir())
    refused(["validate", "scene.yaml", *[f"--set={o}" for o in overrides]], capsys, says)
    refused(["run", "scene.yaml", "--device", "cpu", *[f"--set={o}" for o in overrides]], capsys, says)
    assert sorted(tmp_path.iterdir()) == before


def test_a_long_chain_of_extends_is_refused(tmp_path, capsys):
    (tmp_path / "s0.yaml").write_text(TANK)
    for k in range(1, 12):
        (tmp_path / f"s{k}.yaml").write_text(f"extends: s{k - 1}.yaml\n")
    refused(["validate", str(tmp_path / "s11.yaml")], capsys, "more than 8 scenes in a chain")


def test_yaml_1_2_numbers_are_numbers_and_the_scenes_still_read(tmp_path):
    from warpsph.reader import load_scene, parse_yaml

    assert parse_yaml("[1e-3, 1.0e6, .5, -2, .nan, nan, inf, on]", "x")[:4] == [0.001, 1.0e6, 0.5, -2]
    assert parse_yaml("[nan, inf]", "x") == ["nan", "inf"]
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        assert load_scene(path).name


MESHES = {
    "a face index out of range": (MESH.replace("f 6 14 15", "f 6 14 999"), "names vertex"),
    "a NaN vertex": (MESH.replace("v 0.0554327719506772 0.0", "v nan 0.0", 1), "not a finite point"),
    "a vertex at 1e300": (MESH.replace("v 0.0554327719506772 0.0", "v 1e300 0.0", 1), "not a finite point"),
    "no triangles": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "cannot read the mesh"),
    "not a mesh": ("\x00\x01garbage", "cannot read the mesh"),
}


@pytest.mark.parametrize("case", list(MESHES), ids=list(MESHES))
def test_a_damaged_mesh_is_refused_before_anything_is_built(case, tmp_path, capsys):
    text, says = MESHES[case]
    assert text != MESH
    (tmp_path / "bad.obj").write_text(text)
    scene = (ROOT / "configs" / "mesh_tank.yaml").read_text().replace("meshes/tank.obj", "bad.obj")
    (tmp_path / "scene.yaml").write_text(scene)
    refused(["validate", str(tmp_path / "scene.yaml"), "--device", "cpu"], capsys, says)


SWEEP = f"name: s\nbase: {ROOT / 'configs' / 'hydrostatic.yaml'}\nset: {{time.end_time: 0.02, device: cpu}}\n"
MODELS = {
    "a sweep with a duplicated key": ("sweep", SWEEP + "grid: {physics.viscosity: [0.0]}\ngrid: {}\n", "twice"),
    "a sweep's name '..'": ("sweep", SWEEP.replace("name: s", "name: ..") + "grid: {seed: [1]}\n", "name"),
    "a sweep's runs that share a folder": ("sweep", SWEEP + "list: [{seed: 1}, {seed: 1}]\n", "would share"),
    "a study with a plain nan": (
        "study",
        f"name: t\nscene: {ROOT / 'configs' / 'hydrostatic.yaml'}\nmetric: hydrostatic\nvary: {{seed: [nan]}}\n",
        "vary: the first key's values must be numbers",
    ),
}


@pytest.mark.parametrize("case", list(MODELS), ids=list(MODELS))
def test_sweeps_and_studies_go_through_the_same_reader(case, tmp_path, capsys):
    kind, text, says = MODELS[case]
    (tmp_path / "f.yaml").write_text(text)
    out = tmp_path / "out"
    args = ["batch", str(tmp_path / "f.yaml")] if kind == "sweep" else ["study", "accuracy", str(tmp_path / "f.yaml")]
    refused([*args, "--out", str(out)], capsys, says)
    assert not out.exists()


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished run of the tank with every format and a checkpoint."""
    run = tmp_path_factory.mktemp("finished") / "run"
    scene = run.parent / "tank.yaml"
    scene.write_text(TANK)
    sets = ["--set=output.formats=[npz, vtu, usd]", "--set=output.checkpoint={every_frames: 1}"]
    assert main(["run", str(scene), "--out", str(run), *FAST, *sets]) == 0
    return run


RUN_FILES = {
    "a damaged manifest": ("manifest.json", b"{not json", ["batch-resume"], "manifest"),
    "a damaged resolved scene": ("scene.resolved.yaml", b"name: [", ["export", "render", "resume"], "YAML syntax"),
    "a resolved scene of unknown keys": (
        "scene.resolved.yaml",
        b"colour: 1\n",
        ["export", "resume"],
        "colour",
    ),
    "a truncated npz frame": ("frames/frame_00001.npz", b"PK\x03\x04", ["export"], "npz frame 1 cannot be read"),
    "a frame of unequal arrays": ("frames/frame_00001.npz", "unequal", ["export"], "rows for"),
    "a damaged checkpoint": ("checkpoints/checkpoint_00001.npz", b"\x00" * 100, ["resume"], "checkpoint"),
}


@pytest.mark.parametrize("case", list(RUN_FILES), ids=list(RUN_FILES))
def test_a_run_folders_own_files_are_checked_before_use(case, finished, tmp_path, capsys):
    import shutil

    name, data, commands, says = RUN_FILES[case]
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    if name == "scene.resolved.yaml" and b"colour" in data:
        data = (run / name).read_bytes() + data
    if data == "unequal":
        with np.load(run / name) as f:
            arrays = dict(f)
        arrays["velocity"] = arrays["velocity"][:-1]
        np.savez(run / name, **arrays)
    else:
        (run / name).write_bytes(data)
    before = tree(run)
    for command in commands:
        if command == "export":
            refused(["export", str(run), "--to", "vtu"], capsys, says)
        elif command == "render":
            refused(["render", str(run), "--quiet"], capsys, says)
        elif command == "resume":
            refused(["run", "--resume", str(run), "--quiet", "--end-time", "0.05"], capsys, says)
        else:
            from warpsph.batch import completed

            assert completed(run, "") is None  # a damaged manifest: the run is done again
    assert tree(run) == before


# -- the resolver ---------------------------------------------------------------------------------------
def test_a_rerun_is_refused_and_leaves_the_old_run_byte_identical(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tank.yaml").write_text(TANK)
    assert main(["run", "tank.yaml", *FAST]) == 0
    run = tmp_path / "outputs" / "hydrostatic"
    before = tree(run)
    refused(["run", "tank.yaml", *FAST], capsys, "holds an earlier output; pass --overwrite")
    refused(["validate", "tank.yaml", "--device", "cpu"], capsys, "holds an earlier output")
    refused(["run", "tank.yaml", *FAST, "--set", "time.fps=40"], capsys, "holds an earlier output")
    assert tree(run) == before


def test_overwrite_leaves_no_file_of_the_old_run(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tank.yaml").write_text(TANK)
    assert main(["run", "tank.yaml", *FAST, "--set", "output.formats=[npz, vtu]", "--set", "time.fps=200"]) == 0
    run = tmp_path / "outputs" / "hydrostatic"
    old = set(tree(run))
    assert "frames/frame_00004.npz" in old
    bad = ["run", "tank.yaml", *FAST, "--overwrite", "--set", "physics.viscosity=on"]
    refused(bad, capsys, "physics.viscosity")  # a refused --overwrite removes nothing
    assert set(tree(run)) == old
    assert main(["run", "tank.yaml", *FAST, "--overwrite", "--set", "output.formats=[npz]"]) == 0
    new = set(tree(run))
    assert not any(name.startswith(("vtu", "fluid.pvd")) for name in new)
    assert "frames/frame_00004.npz" not in new and "frames/frame_00001.npz" in new


FOLDERS = {
    # class: (how the output folder is set up, the command's extra arguments, what the line names)
    "a name-resolved folder that is a link": ("link-name", [], "is a symbolic link"),
    "a link as --out": ("link-out", ["--out", "elsewhere-link"], "is a symbolic link"),
    "a link inside the run folder": ("link-inside", ["--resume"], "is a symbolic link"),
    "a folder of other files": ("foreign", ["--overwrite"], "holds files that are not a warpsph output"),
    "a file where the folder goes": ("file", [], "is a file, not a folder"),
    "resume of an empty folder": ("empty", ["--resume"], "holds no run to resume"),
    "a folder another process writes": ("locked", [], "another warpsph process is writing"),
}


@pytest.mark.parametrize("case", list(FOLDERS), ids=list(FOLDERS))
def test_the_resolver_refuses_every_class_with_one_line(case, tmp_path, capsys, monkeypatch):
    setup, extra, says = FOLDERS[case]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tank.yaml").write_text(TANK)
    outside = tmp_path / "outside"
    outside.mkdir()
    folder = tmp_path / "outputs" / "hydrostatic"
    folder.parent.mkdir()
    held = None
    if setup == "link-name":
        folder.symlink_to(outside, target_is_directory=True)
    elif setup == "link-out":
        (tmp_path / "elsewhere-link").symlink_to(outside, target_is_directory=True)
    elif setup == "link-inside":
        assert main(["run", "tank.yaml", *FAST, "--set", "output.checkpoint={every_frames: 1}"]) == 0
        import shutil

        shutil.rmtree(folder / "vtu")
        (folder / "vtu").symlink_to(outside, target_is_directory=True)
        extra = ["--resume", str(folder)]
    elif setup == "foreign":
        folder.mkdir()
        (folder / "thesis.tex").write_text("years of work")
    elif setup == "file":
        folder.write_text("a file")
    elif setup == "empty":
        folder.mkdir()
        extra = ["--resume", str(folder)]
    elif setup == "locked":
        held = paths.lock(folder, "test")
    before = tree(tmp_path)
    args = ["run", *([] if "--resume" in extra else ["tank.yaml"]), *FAST, *extra]
    refused(args, capsys, says)
    assert tree(tmp_path) == before and not any(outside.iterdir())
    if held is not None:
        held.release()


def test_of_two_concurrent_runs_into_one_folder_the_second_refuses(tmp_path):
    (tmp_path / "tank.yaml").write_text(TANK)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "warpsph.cli", "run", "tank.yaml", "--out", "run", "--device", "cpu", "--quiet"]
    first = subprocess.Popen([*cmd, "--end-time", "20"], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True,
                             preexec_fn=interruptible)  # fmt: skip
    deadline = time.monotonic() + 120
    while not (tmp_path / "run" / "scene.resolved.yaml").exists():
        assert time.monotonic() < deadline and first.poll() is None, first.stderr.read()
        time.sleep(0.05)
    second = subprocess.run([*cmd, "--end-time", "0.02", "--overwrite"], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=300)  # fmt: skip
    assert first.poll() is None  # the first was running all along (20 s simulated take minutes here)
    first.send_signal(signal.SIGINT)
    first.wait(timeout=300)
    assert second.returncode == 2 and "another warpsph process is writing" in second.stderr, second.stderr
    assert len(second.stderr.strip().splitlines()) == 1
    assert first.returncode == 130
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["scene"] == "hydrostatic"
    assert manifest["frames"] >= 1


def test_sweeps_of_one_name_from_two_files_do_not_share_a_folder(tmp_path, capsys):
    out = tmp_path / "out"
    (tmp_path / "a.yaml").write_text(SWEEP + "grid: {seed: [1]}\n")
    (tmp_path / "b.yaml").write_text(SWEEP + "grid: {seed: [2]}\n")
    assert main(["batch", str(tmp_path / "a.yaml"), "--out", str(out), "--quiet"]) == 0
    before = tree(out)
    refused(["batch", str(tmp_path / "b.yaml"), "--out", str(out), "--quiet"], capsys, "holds an earlier output")
    refused(["batch", str(tmp_path / "b.yaml"), "--out", str(out), "--quiet", "--resume"], capsys, "not of")
    refused(["batch", str(tmp_path / "a.yaml"), "--out", str(out), "--quiet"], capsys, "pass --resume to finish it")
    assert tree(out) == before
    assert main(["batch", str(tmp_path / "b.yaml"), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert [p.name for p in (out / "s").iterdir() if p.is_dir()] == [next(iter(json.loads(
        (out / "s" / "sweep.json").read_text())["runs"]))]  # fmt: skip


# -- the preflight --------------------------------------------------------------------------------------
FAR = [("container.min", 99990, 0, 0), ("container.max", 100000, 0.2, 0.05),
       ("fluid_blocks.0.min", 99990, 0, 0), ("fluid_blocks.0.max", 99990.1, 0.1, 0.05)]  # fmt: skip
PREFLIGHT = {
    # class: (--set overrides, what the line names)
    "a block outside the container": (["fluid_blocks.0.min=[0.5, 0, 0]", "fluid_blocks.0.max=[0.6, 0.1, 0.05]"],
                                      "fluid_blocks.0: 500 particles lie outside the container"),
    "a block with min > max": (["fluid_blocks.0.min=[0.2, 0, 0]"], "fluid_blocks.0: max must be >= min"),
    "an empty block": (["fluid_blocks.0.max=[0.004, 0.12, 0.05]"], "fluid_blocks.0: from"),
    "an emitter outside": (["emitters=[{position: [1, 1, 1], flow_rate: 1.0e-5, speed: 1, end_time: 0.1}]"],
                           "emitters.0: the nozzle at [1.0, 1.0, 1.0] m pours from outside"),
    "a device this machine lacks": (["device=cuda:7"], "device: 'cuda:7' is not on this machine"),
    "a clock that cannot reach the end": (["time.max_dt=1.0e-9"], "time.max_dt: the longest step"),
    "a fixed step that cannot either": (["time.dt=1.0e-9", "time.fps=20"], "time.dt: the longest step"),
    "too many frames": (["time.fps=1.0e5", "time.end_time=100"], "frames, more than 1000000"),
    "a spacing float32 cannot resolve": ([f"{key}=[{x}, {y}, {z}]" for key, x, y, z in FAR],
                                         "finer than float32 positions resolve"),
    "particles beyond memory": (["particles.spacing=1.0e-5"], "particles.spacing: 1e-05 m gives"),
    "a nozzle wider than memory": (["emitters=[{position: [0.05, 0.1, 0.025], flow_rate: 1.0e3, speed: 1.0e-6, "
                                    "end_time: 1.0e-6}]"], "emitters.0: a nozzle of"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(PREFLIGHT), ids=list(PREFLIGHT))
def test_validate_is_the_preflight_of_run(case, tmp_path, capsys, monkeypatch):
    """``validate`` and ``run`` refuse with the same line (one function), and nothing is written."""
    overrides, says = PREFLIGHT[case]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tank.yaml").write_text(TANK)
    sets = [f"--set={o}" for o in overrides]
    first = refused(["validate", "tank.yaml", *sets], capsys, says)
    assert refused(["run", "tank.yaml", "--quiet", *sets], capsys, says) == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tank.yaml"]


def test_validate_prints_the_counts_and_estimates(tmp_path, capsys):
    (tmp_path / "tank.yaml").write_text(TANK)
    assert main(["validate", str(tmp_path / "tank.yaml"), "--out", str(tmp_path / "run")]) == 0
    line = capsys.readouterr().out
    assert "600 fluid particles" in line and "21 frames" in line and "substeps" in line and "MB on" in line
    assert not (tmp_path / "run").exists()


# -- runs unchanged by being observed -------------------------------------------------------------------
SLAB = f"""
extends: {ROOT / "configs" / "dam_break.yaml"}
name: seen
device: cpu
particles: {{spacing: 0.005715}}
fluid_blocks: [{{min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}}]
container: {{type: box, min: [0, 0, 0], max: [0.4, 0.17145, 0.017145]}}
time: {{end_time: 0.08, fps: 50}}
"""


def frames_of(run: Path) -> list[tuple[float, np.ndarray, np.ndarray]]:
    out = []
    for path in sorted((run / "frames").glob("frame_*.npz")):
        with np.load(path) as f:
            order = np.argsort(f["id"])
            out.append((float(f["time"]), f["position"][order], f["velocity"][order]))
    return out


def test_frames_are_the_same_with_checkpoints_formats_and_probes_on_or_off(tmp_path):
    (tmp_path / "s.yaml").write_text(SLAB)
    plain = ["--set=output.formats=[npz]", "--set=output.fields=[velocity]"]
    observed = ["--set=output.formats=[npz, vtu, usd]", "--set=output.fields=[velocity, density, pressure, color]",
                "--set=output.checkpoint={every_frames: 1, keep: 1}",
                "--set=probes=[{name: p, type: pressure, position: [0.0, 0.02, 0.01], every_substeps: 1},"
                "{name: h, type: elevation, position: [0.03, 0.003, 0.01], height: 0.15, rate: 5000},"
                "{name: f, type: force, target: walls, position: [0, 0, 0]}]"]  # fmt: skip
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "a"), "--quiet", *plain]) == 0
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "b"), "--quiet", *observed]) == 0
    a, b = frames_of(tmp_path / "a"), frames_of(tmp_path / "b")
    assert len(a) == len(b) == 5
    for (ta, xa, va), (tb, xb, vb) in zip(a, b):
        assert ta == tb and np.array_equal(xa, xb) and np.array_equal(va, vb)
    assert np.abs(a[-1][1] - a[0][1]).max() > 0.01  # the column has moved


def test_ctrl_c_says_where_the_run_stopped_and_the_resume_repeats_the_uninterrupted_run(tmp_path):
    (tmp_path / "s.yaml").write_text(
        SLAB + "output: {formats: [npz], fields: [velocity], checkpoint: {every_frames: 1, keep: 1000}}\n"
    )
    # ten frames after the first checkpoint, so that a fast machine is still running when it is seen
    longer = "--set=time.end_time=0.22"
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "full"), "--quiet", longer]) == 0
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "warpsph.cli", "run", str(tmp_path / "s.yaml"), "--out", "cut", "--quiet", longer]
    process = subprocess.Popen(cmd, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible)
    deadline = time.monotonic() + 120
    while not (tmp_path / "cut" / "checkpoints" / "checkpoint_00001.npz").exists():
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    err = process.communicate(timeout=120)[1].strip()
    assert process.returncode == 130 and len(err.splitlines()) == 1, err
    assert err.startswith("interrupted: run seen at t = ") and "are in " in err
    assert f"continue with: warpsph run --resume {tmp_path / 'cut'}" in err
    manifest = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["phase_wall_time_s"]["simulate"] > 0.0
    assert main(["run", "--resume", str(tmp_path / "cut"), "--quiet"]) == 0
    full, cut = frames_of(tmp_path / "full"), frames_of(tmp_path / "cut")
    assert len(full) == len(cut) == 12
    for (ta, xa, va), (tb, xb, vb) in zip(full, cut):
        assert ta == tb and np.array_equal(xa, xb) and np.array_equal(va, vb)


def test_the_scene_format_reference_is_current_and_describes_every_key():
    """docs/scene-format.md is what ``warpsph schema --markdown`` writes, and no key is left without
    a description."""
    from warpsph.scene_format import scene_reference

    text = scene_reference()
    assert (ROOT / "docs" / "scene-format.md").read_text() == text, (
        "run: warpsph schema --markdown > docs/scene-format.md"
    )
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    assert len(rows) >= 144 and all(not line.rstrip().endswith("|  |") for line in rows)


def test_a_run_whose_output_is_redirected_prints_a_line_a_frame_and_keeps_run_log(tmp_path):
    (tmp_path / "tank.yaml").write_text(TANK)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "warpsph.cli", "run", "tank.yaml", "--out", "run", "--device", "cpu",
           "--end-time", "0.1", "--set", "output.checkpoint={every_frames: 1}"]  # fmt: skip
    result = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    frames = [line for line in result.stdout.splitlines() if line.startswith("frame ")]
    assert [line.split(":")[0] for line in frames] == ["frame 0/2", "frame 1/2", "frame 2/2"]
    again = [sys.executable, "-m", "warpsph.cli", "run", "--resume", "run", "--end-time", "0.15", "--quiet"]
    assert subprocess.run(again, cwd=tmp_path, env=env, capture_output=True, timeout=300).returncode == 0
    log = (tmp_path / "run" / "run.log").read_text().splitlines()
    assert sum("frame 2/2" in line for line in log) == 1 and "frame 3/3" in log[-2] and log[-1].endswith("completed")
    assert "resumed from frame 2" in " ".join(log)
