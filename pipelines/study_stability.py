"""Stability suite and map: run stiff and extreme cases and check each ends as it should.

``run_suite`` runs every case of ``configs/stress/suite.yaml`` as its own ``warpsph run`` process
(so even a crash is an outcome) and writes ``stability.csv`` (case, expected, outcome, exit_code,
criterion, steps, wall_time_s). ``run_map`` runs the base scene over sound speed × fixed time step
(as a multiple of the CFL limit λ Δx / c) and writes ``stability_map.csv`` and ``stability_map.png``
with the Courant-number-1 line drawn.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from warpsph.config import read_yaml
from warpsph.errors import ConfigError

OUTCOME = {0: "completes", 2: "rejected", 3: "diverges"}


def as_overrides(changes: dict) -> list[str]:
    """``{"a.b": value}`` → ``["a.b=<value as JSON>"]`` (JSON is YAML, so lists and mappings pass whole)."""
    return [f"{key}={json.dumps(value)}" for key, value in changes.items()]


def run_case(base: Path, overrides: list[str], out: Path) -> dict:
    cmd = [sys.executable, "-m", "pipelines.cli", "run", str(base), "--out", str(out), "--quiet", "--device", "cpu"]
    cmd += [x for o in overrides for x in ("--set", o)]
    start = time.perf_counter()
    result = subprocess.run(cmd, capture_output=True, text=True, env=os.environ, timeout=900)
    manifest = json.loads((out / "manifest.json").read_text()) if (out / "manifest.json").exists() else {}
    outcome = OUTCOME.get(result.returncode, f"crashed({result.returncode})")
    criterion = manifest.get("criterion", "")
    return {
        "outcome": f"diverges:{criterion}" if outcome == "diverges" else outcome,
        "exit_code": result.returncode,
        "criterion": criterion,
        "steps": manifest.get("steps", 0),
        "wall_time_s": round(time.perf_counter() - start, 2),
        "message": (result.stderr.strip().splitlines() or [""])[-1],
    }


def run_suite(suite_path: Path, out_root: Path) -> list[dict]:
    suite = read_yaml(suite_path)
    base = suite_path.parent / suite["base"]
    out = out_root / suite.get("name", "stability")
    rows = []
    for name, case in suite["cases"].items():
        if "expected" not in case:
            raise ConfigError(
                f"{suite_path}: cases.{name}: expected: missing (completes | diverges:<criterion> | rejected)"
            )
        row = {
            "case": name,
            "expected": case["expected"],
            **run_case(base, as_overrides(case.get("set", {})), out / name),
        }
        rows.append(row)
        print(f"{name}: expected {row['expected']}, got {row['outcome']} ({row['wall_time_s']} s)", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "stability.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, ["case", "expected", "outcome", "exit_code", "criterion", "steps", "wall_time_s"],
                                extrasaction="ignore")  # fmt: skip
        writer.writeheader()
        writer.writerows(rows)
    return rows


def run_map(suite_path: Path, out_root: Path, speeds: list[float], factors: list[float]) -> list[dict]:
    """Stable or diverged over sound speed × (fixed Δt / CFL limit)."""
    suite = read_yaml(suite_path)
    base = suite_path.parent / suite["base"]
    scene = read_yaml(base)
    spacing = float(scene["particles"]["spacing"])
    cfl = 0.4
    out = out_root / "stability_map"
    rows = []
    for c in speeds:
        for factor in factors:
            dt = factor * cfl * spacing / c
            sets = [f"physics.eos.speed_of_sound={c}", f"time.dt={dt}", "time.end_time=0.05"]
            result = run_case(base, sets, out / f"c{c:g}_f{factor:g}")
            rows.append({"speed_of_sound": c, "dt_factor": factor, "dt": dt, **result})
    with open(out / "stability_map.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, ["speed_of_sound", "dt_factor", "dt", "outcome", "criterion", "steps"],
                                extrasaction="ignore")  # fmt: skip
        writer.writeheader()
        writer.writerows(rows)
    plot_map(out, rows, cfl)
    return rows


def plot_map(out: Path, rows: list[dict], cfl: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for r in rows:
        stable = r["outcome"] == "completes"
        ax.scatter(r["speed_of_sound"], r["dt_factor"], marker="o" if stable else "x", s=80,
                   c="tab:green" if stable else "tab:red")  # fmt: skip
    ax.axhline(1.0 / cfl, color="k", ls="--", label="Courant number 1 (Δt = Δx / c)")
    ax.axhline(1.0, color="gray", ls=":", label=f"adaptive limit (λ = {cfl})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("speed of sound c (m/s)")
    ax.set_ylabel("fixed Δt / (λ Δx / c)")
    ax.set_title("stability map: o stable, x diverged")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=120)
    plt.close(fig)
