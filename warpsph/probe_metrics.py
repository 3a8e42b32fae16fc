"""Accuracy metrics computed from a run's probes (``probes.csv``), as one reads an experiment's
instruments: a transducer's peak, its time, its pressure-time integral and its mean over a window,
against the experiment's own curve reduced the same way."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from warpsph.config import Scene
from warpsph.errors import ConfigError
from warpsph.reference import lobovsky_peak, lobovsky_pressure

LOBOVSKY_SENSORS = (1, 3, 4)
IMPACT = (2.0, 3.0)  # T = t √(g/H): the first wave's impact on the downstream wall
PLATEAU = (3.0, 5.5)  # T: the quasi-steady run-up after it, before the reflected wave returns
GRID = 0.002  # the step both curves are resampled at for the window means and integrals (at most 1/500 of the window)
REDUCTIONS = ("mean", "peak", "integral")  # a probe metric's reductions of a curve over its window


def probe_series(columns: list[str], values: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and value of the probe column ``name``, its empty cells (rows it was not due) left out."""
    if name not in columns:
        raise ConfigError(f"probes.csv: no column {name!r} (it has {', '.join(columns[1:]) or 'none'})")
    t, v = values[:, 0], values[:, columns.index(name)]
    keep = np.isfinite(v)
    return t[keep], v[keep]


def window_mean(t: np.ndarray, v: np.ndarray, window: tuple[float, float]) -> float:
    """Time mean of a curve over ``window`` (linear between its points; NaN where it does not span it)."""
    return window_integral(t, v, window) / (window[1] - window[0])


def window_integral(t: np.ndarray, v: np.ndarray, window: tuple[float, float]) -> float:
    """∫ v dt over ``window``, the curve linear between its points (NaN where it does not span it)."""
    if len(t) < 2 or t[0] > window[0] or t[-1] < window[1]:
        return math.nan
    step = min(GRID, (window[1] - window[0]) / 500)
    grid = np.arange(window[0], window[1] + 0.5 * step, step)
    y = np.interp(grid, t, v)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(grid)))


def window_peak(t: np.ndarray, v: np.ndarray, window: tuple[float, float]) -> tuple[float, float]:
    """The largest value in ``window`` and its time (NaN, NaN where no point lies in it)."""
    inside = (t >= window[0]) & (t <= window[1])
    if not inside.any():
        return math.nan, math.nan
    k = int(np.argmax(np.where(inside, v, -np.inf)))
    return float(v[k]), float(t[k])


def reduce_curve(t: np.ndarray, v: np.ndarray, window: tuple[float, float], reduce: str) -> float:
    """One of ``REDUCTIONS`` of a curve over ``window``: its time mean, its largest value, or ∫ v dt."""
    if reduce == "peak":
        return window_peak(t, v, window)[0]
    return window_integral(t, v, window) if reduce == "integral" else window_mean(t, v, window)


def read_reference_curve(path: str) -> tuple[np.ndarray, np.ndarray]:
    """A reference curve from a CSV file: time (s) and value (SI) in its first two columns, lines
    starting with ``#`` (its source) and a first line of names skipped, times increasing."""
    try:
        text = Path(path).read_text(encoding="utf-8")
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        if lines and not _numeric(lines[0].split(",")[0]):
            lines = lines[1:]  # a header of names
        data = np.array([[float(x) for x in ln.split(",")[:2]] for ln in lines], dtype=float).reshape(-1, 2)
    except (OSError, UnicodeDecodeError, ValueError, IndexError) as err:
        raise ConfigError(
            f"probe.reference: {path}: not a CSV of time and value ({err}); write 'time,value' rows"
        ) from None
    if len(data) < 2 or not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
        raise ConfigError(f"probe.reference: {path}: needs two or more finite rows, times increasing")
    return data[:, 0], data[:, 1]


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def probe_against_reference(
    columns: list[str], values: np.ndarray, column: str, reference: tuple[np.ndarray, np.ndarray],
    window: tuple[float, float], reduce: str,
) -> dict[str, float | tuple]:  # fmt: skip
    """A probe column of a run against a reference curve (an experiment's, an analytic solution's),
    each reduced over ``window`` (s) the same way (:func:`reduce_curve`): ``probe_error`` is their
    relative difference |ours / theirs − 1| (infinite where the run's samples do not span the
    window); ``_probe`` the run's curve, for the plot."""
    t, v = probe_series(columns, values, column)
    if len(t) > 1 and t[-1] < window[1] <= t[-1] + 1.5 * float(np.median(np.diff(t))):
        window = (window[0], float(t[-1]))  # a window to the run's end: to its last sample, for both
    ours, theirs = reduce_curve(t, v, window, reduce), reduce_curve(*reference, window, reduce)
    error = abs(ours / theirs - 1.0) if theirs != 0.0 and math.isfinite(ours) else math.inf
    return {"probe_error": error, f"probe_{reduce}": ours, f"reference_{reduce}": theirs, "_probe": (t, v)}


def lobovsky_check(scene: Scene) -> None:
    """The scene has the pressure probes the Lobovský metric reads (sensor1, sensor3, sensor4)."""
    have = {p.name for p in scene.probes if p.type == "pressure"}
    missing = [f"sensor{k}" for k in LOBOVSKY_SENSORS if f"sensor{k}" not in have]
    if missing:
        raise ConfigError(f"metric lobovsky2014: the scene needs pressure probes named {', '.join(missing)}")


def lobovsky_curves(columns: list[str], values: np.ndarray, scene: Scene) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Sensors 1, 3 and 4 of a run's probes in T = t √(g/H) and P = p/(ρ0 g H), H the first fluid
    block's height."""
    block = scene.fluid_blocks[0]
    height = block.max[1] - block.min[1]
    g = abs(scene.physics.gravity[1])
    scale_t, scale_p = math.sqrt(g / height), 1.0 / (scene.physics.rest_density * g * height)
    curves = {}
    for k in LOBOVSKY_SENSORS:
        t, p = probe_series(columns, values, f"sensor{k}")
        curves[k] = (t * scale_t, p * scale_p)
    return curves


def lobovsky_metrics(curves: dict[int, tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """Lobovský et al. 2014 (H = 300 mm) at sensors 1, 3 and 4 (:func:`lobovsky_curves`): sensor 1's
    impact peak and its time (in T ∈ [2, 3]), beside the digitised curve's peak and beside the
    experiment's 100 repeats (``peak1_median_error`` against their median; ``peak1_in_band`` 1 where
    it lies between their 2.5 % and 97.5 % percentiles); at each sensor the pressure-time integral over the
    impact (T ∈ [2, 3]) and the mean plateau after it (T ∈ [3, 5.5]); each beside the digitised
    reference curve reduced the same way, as a relative error. ``plateau_rms``, the RMS of the three
    plateau errors, is the study's error: the plateau is the part of the record that repeats from
    run to run of the experiment, the peak the least."""
    out: dict[str, float] = {}
    plateau_errors = []
    for k, (tt, pp) in curves.items():
        tt_ref, pp_ref = lobovsky_pressure(k)
        if k == 1:
            peak, at = window_peak(tt, pp, IMPACT)
            peak_ref, at_ref = window_peak(tt_ref, pp_ref, IMPACT)
            median, low, high = lobovsky_peak(1)
            out |= {"peak1": peak, "peak1_error": peak / peak_ref - 1, "peak1_T": at, "peak1_T_error": at / at_ref - 1,
                    "peak1_median_error": peak / median - 1, "peak1_in_band": float(low <= peak <= high)}  # fmt: skip
        impulse, impulse_ref = window_integral(tt, pp, IMPACT), window_integral(tt_ref, pp_ref, IMPACT)
        plateau, plateau_ref = window_mean(tt, pp, PLATEAU), window_mean(tt_ref, pp_ref, PLATEAU)
        out |= {f"impulse{k}": impulse, f"impulse{k}_error": impulse / impulse_ref - 1,
                f"plateau{k}": plateau, f"plateau{k}_error": plateau / plateau_ref - 1}  # fmt: skip
        plateau_errors.append(plateau / plateau_ref - 1)
    out["plateau_rms"] = float(np.sqrt(np.mean(np.square(plateau_errors))))
    return out
