"""Issue 32: schemes behind one interface. Every ``physics.solver`` the scene format accepts has a
scheme in the registry, each meets the protocol, and the driver builds whichever it is handed."""

import typing

import numpy as np
import pytest

from warpsph.config import Physics
from warpsph.reader import scene_from_dict
from warpsph.schemes import SCHEMES, Scheme, scheme_class

SOLVERS = typing.get_args(Physics.model_fields["solver"].annotation)
MEMBERS = [name for name in Scheme.__dict__ if not name.startswith("_")]
MEMBERS += [name for name in Scheme.__annotations__ if name not in MEMBERS]


def test_every_solver_the_format_accepts_has_a_scheme():
    assert sorted(SOLVERS) == sorted(SCHEMES)


@pytest.mark.parametrize("solver", SOLVERS)
def test_each_scheme_meets_the_protocol_and_runs_in_the_driver(solver):
    cls = scheme_class(solver)
    assert cls.name == solver
    assert {"name", "SCALARS", "sound_speed", "density_remedy", "device_arrays", "create", "accelerations",
            "correct", "report"} <= set(MEMBERS)  # fmt: skip
    for member in MEMBERS:
        assert hasattr(cls, member), (solver, member)
    from warpsph.run import build_solver

    scene = scene_from_dict({
        "name": "s", "device": "cpu", "particles": {"spacing": 0.02},
        "fluid_blocks": [{"min": [0, 0, 0], "max": [0.1, 0.1, 0.1]}],
        "container": {"type": "box", "min": [0, 0, 0], "max": [0.2, 0.2, 0.2]},
        "physics": {"solver": solver}, "time": {"end_time": 0.01},
    })  # fmt: skip
    sim = build_solver(scene)
    assert isinstance(sim.scheme, cls)
    sim.advance_to(0.005)
    assert sim.steps > 0 and np.isfinite(sim.field("position")).all()
    assert set(sim.scheme.report()) <= {"density", "divergence"}
