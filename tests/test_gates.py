"""Gates: wall particles that hold the fluid, then move at a set velocity (a dam-break gate lifted)."""

from pathlib import Path

import numpy as np
import pytest

from warpsph.errors import ConfigError
from warpsph.reader import load_scene, scene_from_dict
from warpsph.run import build_solver

ROOT = Path(__file__).parents[1]
A, DX = 0.05715, 0.005715  # the dam break's column width and a/10


def dam_break(*extra: str):
    slab = 4 * DX
    return load_scene(
        ROOT / "configs" / "dam_break.yaml",
        [
            "device=cpu",
            f"particles.spacing={DX}",
            f"fluid_blocks.0.max=[{A}, {2 * A}, {slab}]",
            f"container.max=[0.4, 0.17145, {slab}]",
            *extra,
        ],
    )


def gate(velocity: tuple[float, float, float], start_time: float = 0.0) -> str:
    box = f"min: [{A}, 0.0, 0.0], max: [{A + 2 * DX}, {3 * A}, {4 * DX}]"
    return f"gates=[{{{box}, velocity: {list(velocity)}, start_time: {start_time}}}]"


def front(solver) -> float:
    return float(solver.field("position")[:, 0].max() + DX / 2) / A


def test_a_gate_at_rest_holds_the_column_that_runs_out_without_it():
    held, free = build_solver(dam_break(gate((0.0, 0.0, 0.0)))), build_solver(dam_break())
    for solver in (held, free):
        solver.advance_to(0.1)
    assert front(held) < 1.05 < 1.5 < front(free)


def test_gate_particles_move_at_their_velocity_from_their_start_time():
    solver = build_solver(dam_break(gate((0.0, 1.0, 0.0), start_time=0.01)))
    first = solver.walls.gates.first
    before = solver.walls.x.numpy()
    solver.advance_to(0.02)
    solver.substep(1.0)  # places the gates at the clock's time, then steps
    t = float(solver.clock.numpy()[0]) - float(solver.clock.numpy()[1])
    after = solver.walls.x.numpy()
    np.testing.assert_array_equal(after[:first], before[:first])  # the container stays
    shift = after[first:] - solver.walls.gates.origin.numpy()
    np.testing.assert_allclose(shift[:, 1], t - 0.01, rtol=1e-4)
    np.testing.assert_array_equal(shift[:, [0, 2]], 0.0)


def test_gates_need_a_container_and_a_support_radius_of_thickness():
    scene = dam_break(gate((0.0, 1.0, 0.0))).model_dump(mode="json")
    with pytest.raises(ConfigError, match="needs a container"):
        scene_from_dict({**scene, "container": None})
    scene["gates"][0]["max"][0] = A + 0.5 * DX
    with pytest.raises(ConfigError, match="gates.0: thinner than the support radius"):
        scene_from_dict(scene)


def test_a_gate_pushing_into_still_fluid_compresses_it_in_the_continuity_density():
    """A gate moving into fluid at rest (no gravity): Σ_b Ψ_b (v_i − v_b)·∇W_ib > 0 raises the
    density beside it; a wall taken to be at rest would leave it at ρ0."""
    solver = build_solver(dam_break(gate((-0.5, 0.0, 0.0)), "physics.density=continuity", "physics.gravity=[0, 0, 0]"))
    for _ in range(3):
        solver.substep(1.0)
    x, rho = solver.field("position"), solver.field("density")
    beside = x[:, 0] > A - 2 * DX
    far = x[:, 0] < A - 5 * DX
    assert rho[beside].mean() > 1000.0 * (1 + 1e-4)
    np.testing.assert_allclose(rho[far], 1000.0, rtol=1e-6)
