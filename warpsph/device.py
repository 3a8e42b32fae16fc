"""Warp start-up and device choice."""

from __future__ import annotations

import os
import sys
import tempfile

import warp as wp

NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"


def init_warp() -> None:
    """Initialise Warp once, quietly: its banner is dropped, and so is the native warning that a
    machine without a GPU has no CUDA driver (expected here; errors keep their single line)."""
    if getattr(init_warp, "done", False):
        return
    wp.config.log_level = 30
    with tempfile.TemporaryFile(mode="w+") as captured:
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        for line in captured.read().splitlines():
            if NO_DRIVER not in line:
                print(line, file=sys.stderr)
    init_warp.done = True


def resolve_device(name: str) -> str:
    """``auto`` → the first CUDA device if Warp sees one, else ``cpu``."""
    init_warp()
    if name == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    return name
