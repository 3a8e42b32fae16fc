"""Batch runs from a sweep file, on one code path for every executor: in-process (default), a local
process pool (``--workers N``), or dask.distributed (``--dask --workers N`` starts a LocalCluster,
``--scheduler tcp://HOST:PORT`` uses a running one). One task per run; each writes into
``<out>/<sweep>/<run-id>/``, a folder every worker can reach.

    name: example
    base: ../dam_break.yaml            # relative to the sweep file
    set: {time.end_time: 0.05}         # common overrides
    grid: {physics.viscosity: [0.0, 1.0e-3], physics.artificial_viscosity: [0.02, 0.05]}
    # or  zip: {key: [...], other.key: [...]}  (same lengths)   or  list: [{key: value, ...}, ...]
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator

from warpsph.config import load_model, scene_from_dict, scene_with
from warpsph.errors import ConfigError


class Sweep(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    base: str
    common: dict[str, object] = Field(default={}, alias="set")
    grid: dict[str, list] | None = None
    zipped: dict[str, list] | None = Field(default=None, alias="zip")
    runs: list[dict[str, object]] | None = Field(default=None, alias="list")

    @model_validator(mode="after")
    def _one_kind(self) -> Sweep:
        if sum(bool(k) for k in (self.grid, self.zipped, self.runs)) != 1:
            raise ValueError("give exactly one of grid, zip or list")
        if self.zipped and len({len(v) for v in self.zipped.values()}) != 1:
            raise ValueError("zip: every list must have the same length")
        return self

    def points(self) -> list[dict[str, object]]:
        """The parameter values of every run, in order."""
        if self.grid:
            keys = list(self.grid)
            return [dict(zip(keys, values)) for values in itertools.product(*self.grid.values())]
        if self.zipped:
            keys = list(self.zipped)
            return [dict(zip(keys, values)) for values in zip(*self.zipped.values())]
        return list(self.runs)


def run_id(params: dict[str, object]) -> str:
    """Deterministic, readable id: the varied values, then a hash of all of them."""
    readable = "_".join(f"{key.split('.')[-1]}{json.dumps(v)}" for key, v in params.items())
    digest = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:8]
    safe = "".join(c if c.isalnum() or c in "._-" else "-" for c in readable)[:60]
    return f"{safe}-{digest}"


def expand(path: Path) -> tuple[Sweep, list[dict]]:
    """The sweep's runs, each validated as a scene (an unknown key path fails here, before any run)."""
    sweep = load_model(Sweep, path)
    base = (path.parent / sweep.base).resolve()
    if not base.is_file():
        raise ConfigError(f"{path}: base: {sweep.base} not found")
    runs = []
    for params in sweep.points():
        scene = scene_with(base, {**sweep.common, **params}, f"{path} (run {params})")  # raises ConfigError
        runs.append({"id": run_id(params), "params": params, "scene": scene.model_dump(mode="json")})
    return sweep, runs


def run_one(spec: dict) -> dict:
    """One run in whatever process the executor chose; failures become records, not exceptions."""
    from warpsph.device import init_warp
    from warpsph.errors import SimulationDiverged
    from warpsph.run import run_scene

    init_warp()
    out = Path(spec["out"])
    record = {"run": spec["id"], **spec["params"]}
    try:
        scene = scene_from_dict(spec["scene"], spec["id"])
        manifest = run_scene(scene, out, device=spec.get("device"), progress=False)
    except SimulationDiverged as exc:
        manifest = json.loads((out / "manifest.json").read_text())
        manifest.setdefault("diagnostic", str(exc))
    except Exception as exc:  # a crash of one run must not stop the others
        return {**record, "status": "failed", "diagnostic": f"{type(exc).__name__}: {exc}"}
    return {
        **record,
        "status": manifest["status"],
        "particles": manifest["particles"],
        "steps": manifest["steps"],
        "wall_time_s": round(manifest["wall_time_s"], 3),
        "density_error_max": manifest["density_error"]["max"],
        "diagnostic": manifest.get("diagnostic", ""),
    }


class InProcess:
    """The sequential executor: the same submit/result interface, run at once."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future

    def shutdown(self) -> None:
        pass


def make_executor(workers: int, dask: bool, scheduler: str | None):
    if scheduler or dask:
        from distributed import Client, LocalCluster

        if scheduler:
            return Client(scheduler)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster)
    if workers > 1:
        import multiprocessing

        return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    return InProcess()


def close_executor(executor) -> None:
    if hasattr(executor, "cluster") and executor.cluster is not None:
        cluster = executor.cluster
        executor.close()
        cluster.close()
    elif hasattr(executor, "close"):
        executor.close()
    else:
        executor.shutdown()


def completed(out: Path) -> bool:
    manifest = out / "manifest.json"
    return manifest.is_file() and json.loads(manifest.read_text()).get("status") == "completed"


def execute(
    runs: list[dict], label: str, workers: int = 1, dask: bool = False, scheduler: str | None = None,
    progress: bool = True,
) -> dict[str, dict]:  # fmt: skip
    """Run specs ({id, params, scene, out, device}) on the chosen executor; records by run id."""
    from rich.progress import Progress

    executor = make_executor(workers, dask, scheduler)
    records = {}
    try:
        futures = [(run, executor.submit(run_one, run)) for run in runs]
        with Progress(disable=not progress) as bar:
            task = bar.add_task(label, total=len(futures))
            for run, future in futures:
                records[run["id"]] = future.result()
                bar.advance(task)
    finally:
        close_executor(executor)
    return records


def run_batch(
    path: Path,
    out_root: Path,
    workers: int = 1,
    dask: bool = False,
    scheduler: str | None = None,
    resume: bool = False,
    devices: list[str] | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run a sweep; returns one record per run and writes ``summary.csv`` and ``summary.md``."""
    sweep, runs = expand(path)
    out = out_root / sweep.name
    out.mkdir(parents=True, exist_ok=True)
    devices = devices or ["cpu"]
    todo = []
    for k, run in enumerate(runs):
        run["out"] = str(out / run["id"])
        run["device"] = devices[k % len(devices)]
        if not (resume and completed(Path(run["out"]))):
            todo.append(run)
    records = execute(todo, sweep.name, workers, dask, scheduler, progress)
    rows = []
    for run in runs:
        if run["id"] in records:
            rows.append(records[run["id"]])
        else:
            manifest = json.loads((Path(run["out"]) / "manifest.json").read_text())
            rows.append({"run": run["id"], **run["params"], "status": manifest["status"], "skipped": "resume",
                         "particles": manifest["particles"], "steps": manifest["steps"],
                         "wall_time_s": round(manifest["wall_time_s"], 3)})  # fmt: skip
    write_summary(out, rows)
    return rows


def write_summary(out: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with open(out / "summary.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)
    lines = [f"| {' | '.join(columns)} |", f"|{' --- |' * len(columns)}"]
    lines += [f"| {' | '.join(str(row.get(c, '')) for c in columns)} |" for row in rows]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def gpu_devices() -> list[str]:
    """One Warp device per visible GPU (``CUDA_VISIBLE_DEVICES`` respected), else the CPU."""
    import warp as wp

    from warpsph.device import init_warp

    init_warp()
    count = wp.get_cuda_device_count() if wp.is_cuda_available() else 0
    return [f"cuda:{i}" for i in range(count)] or ["cpu"]
