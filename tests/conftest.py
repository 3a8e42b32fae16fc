import pytest
import warp as wp

from warpsph.core import driver
from warpsph.core.neighbors import NeighborSearch

wp.config.log_level = 30
wp.config.quiet = True


@pytest.fixture(params=["half", "full"])
def lists_kind(request, monkeypatch):
    """Each fluid pair listed once (the CPU's lists) or both ways (a GPU's, whose passes read two
    neighbours a turn over rows of odd and even length, and whose cells are as wide along x as
    along y and z), so that the CPU runs a GPU's passes and walks too."""
    monkeypatch.setattr(NeighborSearch, "HALF_ON_CPU", request.param == "half")
    if request.param == "full":
        monkeypatch.setattr(driver, "CPU_X_SPLIT", 1)
    return request.param
