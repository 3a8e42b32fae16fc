"""The solver core that schemes share: particle state, neighbour search, boundaries, forces,
integration and the driver that runs chunks of substeps."""
