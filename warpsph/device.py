"""Warp start-up and device choice."""

from __future__ import annotations

import os
import sys
import tempfile

import warp as wp

from warpsph.errors import ConfigError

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
    """``auto`` → the first CUDA device if Warp sees one, else ``cpu``; ``cuda`` → ``cuda:0``. A device
    this machine does not have is a :class:`ConfigError` naming the ones it has."""
    init_warp()
    gpus = wp.get_cuda_device_count() if wp.is_cuda_available() else 0
    if name == "auto":
        return "cuda:0" if gpus else "cpu"
    if name == "cpu":
        return name
    kind, _, index = name.partition(":")
    if kind == "cuda" and (index or "0").isdigit() and int(index or 0) < gpus:
        return f"cuda:{int(index or 0)}"
    have = ", ".join(["cpu", *(f"cuda:{k}" for k in range(gpus))])
    raise ConfigError(f"device: {name!r} is not on this machine (it has {have}); pass --device auto or one of those")
