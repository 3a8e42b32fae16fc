"""A term the scene does not use is not compiled into its kernels and allocates no arrays."""

import re
from pathlib import Path

import numpy as np
import warp as wp

from warpsph.core.accelerations import acceleration_kernel
from warpsph.core.driver import Simulation
from warpsph.reader import scene_from_dict

MUELLER_VISCOSITY = re.compile(r"(?<![A-Za-z_])viscosity_acceleration")


def scene(**physics):
    return scene_from_dict(
        {
            "name": "terms",
            "device": "cpu",
            "particles": {"spacing": 0.01},
            "fluid_blocks": [{"min": [0, 0, 0], "max": [0.05, 0.05, 0.05]}],
            "physics": physics,
            "time": {"end_time": 0.01},
        }
    )


def generated_source(kernel: wp.Kernel) -> str:
    cache = Path(wp.config.kernel_cache_dir)
    files = list(cache.glob(f"wp_{kernel.module.name}_*/*.cpp"))
    assert files, f"no generated code for {kernel.module.name} in {cache}"
    return files[0].read_text()


def stepped(solver: Simulation) -> Simulation:
    solver.substep(1.0)
    return solver


def make(s) -> Simulation:
    x = np.random.default_rng(0).uniform(0, 0.05, (200, 3))
    return stepped(Simulation(s, x, np.zeros_like(x)))


def accelerations_of(solver: Simulation):
    """The accelerations kernel the solver's WCSPH launches."""
    nbrs = solver.neighbors
    return acceleration_kernel(solver.terms, True, nbrs.half, nbrs.lanes(solver.count))


def test_surface_tension_off_compiles_no_surface_tension_and_allocates_no_normals():
    plain = make(scene())
    assert plain.state.normal is None and plain.walls is None
    source = generated_source(accelerations_of(plain))
    assert "surface_tension_acceleration" not in source
    assert not MUELLER_VISCOSITY.search(source)  # not the artificial_viscosity_acceleration's name either

    tension = make(scene(surface_tension={"coefficient": 0.1}, viscosity=0.01))
    assert tension.state.normal is not None and tension.state.normal.shape == (200,)
    source = generated_source(accelerations_of(tension))
    assert "surface_tension_acceleration" in source and MUELLER_VISCOSITY.search(source)
    assert accelerations_of(plain) is not accelerations_of(tension)
