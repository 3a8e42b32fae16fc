"""configs/lobovsky2014.yaml against the reference it is measured with (Lobovský et al. 2014, the
project's copy of the digitised sensor curves, warpsph/data/lobovsky2014_h300_pressure.csv)."""

from pathlib import Path

import numpy as np
import pytest

from warpsph.reader import load_scene
from warpsph.reference import DATA, lobovsky_pressure, lobovsky_rows

ROOT = Path(__file__).parents[1]


def test_the_scene_has_the_papers_column_tank_and_sensors():
    scene = load_scene(ROOT / "configs" / "lobovsky2014.yaml")
    block, tank = scene.fluid_blocks[0], scene.container
    assert np.allclose(np.subtract(block.max, block.min), [0.6, 0.3, 0.15])  # L, H, the tank's width
    assert np.allclose(np.subtract(tank.max, tank.min)[[0, 2]], [1.61, 0.15])
    rows = lobovsky_rows()
    assert len(rows) == 238 and (DATA / "lobovsky2014_h300_pressure.csv").read_text().startswith("# Lobovsky")
    sensors = {int(s): h / 1000.0 for s, h in rows[:, :2]}
    assert sorted(sensors) == [1, 3, 4]
    probes = {p.name: p for p in scene.probes}
    for k, height in sensors.items():
        x, y, z = probes[f"sensor{k}"].position
        assert (x, z) == pytest.approx((1.61, 0.075)) and y == pytest.approx(height)  # the wall's centre line


def test_the_reference_curves_load_with_sensor_1s_impact():
    """Sensor 1 (3 mm) feels the front at T = t √(g/H) ≈ 2.4 and peaks above 2 ρ g H; sensor 4 (80 mm),
    above the first wave, much less."""
    t1, p1 = lobovsky_pressure(1)
    t4, p4 = lobovsky_pressure(4)
    assert 2.3 < t1[np.argmax(p1)] < 2.6 and p1.max() > 2.0
    assert p4.max() < 0.5 * p1.max()
    with pytest.raises(ValueError, match="no curve of sensor 2"):
        lobovsky_pressure(2)
