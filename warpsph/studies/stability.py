"""Stability suite and map: run stiff and extreme cases and check each ends as it should.

Both run through the batch executors (``warpsph/batch.py``: in-process, a process pool or dask),
one task per case, so a crash of one case is its outcome and the others go on. ``run_suite`` runs
every case of ``configs/stress/suite.yaml`` and writes ``stability.csv`` (case, expected, outcome,
exit_code, criterion, steps, wall_time_s). A case whose overrides make an invalid scene is
``rejected`` before it runs, as ``warpsph run`` would reject it (exit code 2, nothing written).
``run_map`` runs the base scene over sound speed × fixed time step (as a multiple of the CFL limit
λ Δx / c) with the Courant-number stop switched off, to find where the scheme itself fails, and
DFSPH over its fixed time step (a multiple of its flow limit λ Δx / √(2 g H)); it writes
``stability_map.csv`` and ``stability_map.png`` with the Courant-number-1 line drawn.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from warpsph.batch import execute
from warpsph.config import NAME_PATTERN
from warpsph.errors import ConfigError
from warpsph.paths import Mode, claim_group
from warpsph.reader import load_model, read_yaml, scene_with


class Case(BaseModel):
    model_config = ConfigDict(extra="forbid")

    set: dict[str, object] = {}
    """Overrides of the base scene."""
    expected: str = Field(pattern=r"^(completes|rejected|diverges:[a-z_]+)$")
    """completes | diverges:<criterion> | rejected."""


class Suite(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field("stability", pattern=NAME_PATTERN)
    base: str
    """The base scene, relative to the suite file."""
    cases: dict[str, Case] = Field(min_length=1)


OUTCOME = {"completed": ("completes", 0), "rejected": ("rejected", 2), "diverged": ("diverges", 3)}
COLUMNS = ["case", "expected", "outcome", "exit_code", "criterion", "steps", "wall_time_s"]


def outcome(record: dict) -> dict:
    """A batch record as the suite reports it: what ``warpsph run`` would have ended with."""
    name, code = OUTCOME.get(record["status"], ("crashed", 1))
    criterion = record.get("criterion", "")
    return {
        "outcome": f"diverges:{criterion}" if name == "diverges" else name,
        "exit_code": code,
        "criterion": criterion,
        "steps": record.get("steps", 0),
        "wall_time_s": record.get("wall_time_s", 0.0),
        "message": record.get("diagnostic", ""),
    }


def run_cases(
    source: Path,
    base: Path,
    cases: dict[str, dict],
    out: Path,
    label: str,
    workers: int,
    dask: bool,
    mode: Mode = "new",
) -> dict[str, dict]:
    """Run {case: overrides} of the base scene on the CPU into ``out`` (claimed whole for the suite
    file ``source``, in ``mode``: :func:`warpsph.paths.claim_group`); outcome rows by case."""
    specs, rows = [], {}
    for name, changes in cases.items():
        try:
            scene = scene_with(base, changes, f"{label} (case {name})")
        except ConfigError as exc:
            rows[name] = outcome({"status": "rejected", "diagnostic": str(exc)})
            continue
        specs.append({"id": name, "params": {}, "scene": scene.model_dump(mode="json"), "out": str(out / name),
                      "device": "cpu", "resume": mode == "resume", "digest": scene.digest()})  # fmt: skip
    digests = [(spec["id"], spec["digest"]) for spec in specs]
    with claim_group(out.parent, out.name, "study", source, digests, mode, label):
        records, interrupted = execute(specs, label, workers, dask, progress=False)
    if interrupted:
        raise KeyboardInterrupt(f"{label}: stopped; the cases that finished are under {out}")
    rows.update({name: outcome(record) for name, record in records.items()})
    return {name: rows[name] for name in cases}


def write_csv(path: Path, rows: list[dict], columns: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def run_suite(suite_path: Path, out_root: Path, workers: int = 2, dask: bool = False, mode: Mode = "new") -> list[dict]:
    suite = load_model(Suite, suite_path)
    base = suite_path.parent / suite.base
    cases = {name: case.set for name, case in suite.cases.items()}
    results = run_cases(suite_path, base, cases, out_root / suite.name, str(suite_path), workers, dask, mode)
    rows = [{"case": name, "expected": suite.cases[name].expected, **row} for name, row in results.items()]
    for row in rows:
        print(f"{row['case']}: expected {row['expected']}, got {row['outcome']} ({row['wall_time_s']} s)", flush=True)
    write_csv(out_root / suite.name / "stability.csv", rows, COLUMNS)
    return rows


def run_map(
    suite_path: Path,
    out_root: Path,
    speeds: list[float],
    factors: list[float],
    workers: int = 2,
    dask: bool = False,
    mode: Mode = "new",
) -> list[dict]:
    """Stable or diverged over sound speed × (fixed Δt / CFL limit) for WCSPH, and over (fixed Δt /
    its flow CFL limit λ Δx / √(2 g H), H the column's height) for DFSPH, which has no sound speed."""
    base = suite_path.parent / load_model(Suite, suite_path).base
    raw = read_yaml(base)
    spacing = float(raw["particles"]["spacing"])
    column = raw["fluid_blocks"][0]
    flow_speed = math.sqrt(2.0 * 9.81 * (column["max"][1] - column["min"][1]))
    cfl = 0.4
    grid = {f"c{c:g}_f{f:g}": {"solver": "wcsph", "speed_of_sound": c, "dt_factor": f, "dt": f * cfl * spacing / c}
            for c in speeds for f in factors}  # fmt: skip
    grid |= {f"dfsph_f{f:g}": {"solver": "dfsph", "speed_of_sound": None, "dt_factor": f,
                               "dt": f * cfl * spacing / flow_speed} for f in factors}  # fmt: skip
    cases = {
        name: {"physics.solver": cell["solver"], "time.dt": cell["dt"], "time.end_time": 0.05,
               "monitor.max_courant": 1.0e9,  # the scheme's own limit is what the map looks for
               **({"physics.eos.speed_of_sound": cell["speed_of_sound"]} if cell["speed_of_sound"] else {})}
        for name, cell in grid.items()
    }  # fmt: skip
    out = out_root / "stability_map"
    results = run_cases(suite_path, base, cases, out, f"{suite_path} map", workers, dask, mode)
    rows = [{**cell, **results[name]} for name, cell in grid.items()]
    columns = ["solver", "speed_of_sound", "dt_factor", "dt", "outcome", "criterion", "steps"]
    write_csv(out / "stability_map.csv", rows, columns)
    plot_map(out, rows, cfl)
    return rows


def plot_map(out: Path, rows: list[dict], cfl: float) -> None:
    """WCSPH over sound speed × Δt factor on the left, DFSPH over its Δt factor on the right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, side) = plt.subplots(1, 2, figsize=(7.5, 4.5), sharey=True, gridspec_kw={"width_ratios": [4, 1]})
    for r in rows:
        stable = r["outcome"] == "completes"
        style = {"marker": "o" if stable else "x", "s": 80, "c": "tab:green" if stable else "tab:red"}
        if r["solver"] == "dfsph":
            side.scatter(0.0, r["dt_factor"], **style)
        else:
            ax.scatter(r["speed_of_sound"], r["dt_factor"], **style)
    ax.axhline(1.0 / cfl, color="k", ls="--", label="Courant number 1 (Δt = Δx / c)")
    for axis in (ax, side):
        axis.axhline(1.0, color="gray", ls=":", label=f"adaptive limit (λ = {cfl})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("speed of sound c (m/s)")
    ax.set_ylabel("fixed Δt / its adaptive limit")
    ax.set_title("WCSPH: Δt / (λ Δx / c)")
    side.set_title("DFSPH:\nΔt / (λ Δx / √(2gH))", fontsize=9)
    side.set_xticks([])
    ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("stability map: o stable, x diverged")
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=120)
    plt.close(fig)
