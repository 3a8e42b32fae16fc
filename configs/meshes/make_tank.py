"""Write ``tank.obj``: a closed octagonal tank (a prism 0.12 m across, 0.1 m high), for the mesh scene.

python configs/meshes/make_tank.py
"""

from pathlib import Path

import meshio
import numpy as np

SIDES, RADIUS, HEIGHT = 8, 0.06, 0.1


def octagonal_prism() -> tuple[np.ndarray, np.ndarray]:
    angles = np.arange(SIDES) * 2 * np.pi / SIDES + np.pi / SIDES
    ring = np.stack([RADIUS * np.cos(angles), np.zeros(SIDES), RADIUS * np.sin(angles)], 1)
    vertices = np.concatenate([ring, ring + [0, HEIGHT, 0], [[0, 0, 0], [0, HEIGHT, 0]]])
    bottom, top = 2 * SIDES, 2 * SIDES + 1
    faces = []
    for k in range(SIDES):
        a, b = k, (k + 1) % SIDES
        faces += [(a, b + SIDES, b), (a, a + SIDES, b + SIDES)]  # side, wound with outward normals
        faces += [(bottom, a, b), (top, b + SIDES, a + SIDES)]  # bottom and top caps
    return vertices, np.array(faces)


if __name__ == "__main__":
    vertices, faces = octagonal_prism()
    meshio.write(Path(__file__).with_name("tank.obj"), meshio.Mesh(vertices, [("triangle", faces)]))
