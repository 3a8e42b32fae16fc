"""The paper's HSV colouring (Wang 2023, Algorithm 1) against Python's colorsys."""

import colorsys
import math

import numpy as np
import warp as wp

from warpsph.color import hsv_to_rgb, paper_color


@wp.kernel
def _hsv(hsv: wp.array(dtype=wp.vec3), rgb: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    c = hsv[i]
    rgb[i] = hsv_to_rgb(c[0], c[1], c[2])


@wp.kernel
def _paper(xy: wp.array(dtype=wp.vec2), scale: float, exponent: float, rgb: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    rgb[i] = paper_color(xy[i][0], xy[i][1], scale, exponent)


def run_hsv(hsv: np.ndarray) -> np.ndarray:
    out = wp.zeros(len(hsv), dtype=wp.vec3, device="cpu")
    wp.launch(_hsv, len(hsv), inputs=[wp.array(hsv, dtype=wp.vec3, device="cpu"), out], device="cpu")
    return out.numpy()


def test_hsv_matches_colorsys_in_every_sector():
    rng = np.random.default_rng(0)
    n = 3000
    hue6 = rng.uniform(0, 6, n)
    hue6[:6] = np.arange(6) + 0.5  # at least one sample in each sector
    hsv = np.stack([hue6, rng.uniform(0, 1, n), rng.uniform(0, 1, n)], 1)
    expected = np.array([colorsys.hsv_to_rgb(h / 6, s, v) for h, s, v in hsv])
    np.testing.assert_allclose(run_hsv(hsv), expected, atol=1e-5)
    assert set(np.floor(hue6).astype(int)) == set(range(6))


def test_paper_color_hue_follows_velocity_angle_and_saturation_its_magnitude():
    rng = np.random.default_rng(1)
    angle = rng.uniform(-math.pi, math.pi, 500)
    speed = rng.uniform(0, 2.0, 500)
    xy = np.stack([speed * np.cos(angle), speed * np.sin(angle)], 1)
    out = wp.zeros(len(xy), dtype=wp.vec3, device="cpu")
    wp.launch(_paper, len(xy), inputs=[wp.array(xy, dtype=wp.vec2, device="cpu"), 1.5, 2.0, out], device="cpu")
    hue = (angle + math.pi) / (2 * math.pi)
    sat = np.minimum((speed / 1.5) ** 2, 1.0)
    expected = np.array([colorsys.hsv_to_rgb(h % 1.0, s, 1.0) for h, s in zip(hue, sat)])
    np.testing.assert_allclose(out.numpy(), expected, atol=1e-4)
