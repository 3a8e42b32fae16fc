"""Registers and spills of the GPU passes, without a GPU: each pass compiled for sm_90 (H100) by
Warp's NVRTC to PTX, then assembled by ``ptxas -v`` (the CUDA toolkit's; a PTX ISA newer than that
ptxas is relabelled to its own, which these passes do not need). Where a pass needs more
registers, fewer of its threads fit an SM (65,536 registers: at most 2,048 threads, 1,536 at 40).

    python -m benchmarks.ptx_registers [--ptxas ptxas] [--out outputs/ptx]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import warp as wp


def passes() -> dict[str, wp.Kernel]:
    """The main passes of a WCSPH box (Tait, viscosity, artificial viscosity, Adami walls, summation;
    with and without surface tension) and DFSPH's, at one and four threads a row."""
    from warpsph.core.accelerations import acceleration_kernel, normals_kernel
    from warpsph.core.terms import Terms
    from warpsph.schemes import dfsph
    from warpsph.schemes.wcsph import density_kernel

    kernels = {}
    for tension in (False, True):
        terms = Terms(tait=True, clamp_negative_pressure=True, viscosity=True, artificial_viscosity=True,
                      surface_tension=tension, surface_only=tension, boundary="adami2012", wall_friction=False,
                      moving_walls=False, summation=True, periodic=False)  # fmt: skip
        for lanes in (1, 4):
            kernels[f"density, tension {tension}, {lanes} a row"] = density_kernel(terms, False, lanes)
            kernels[f"accelerations, tension {tension}, {lanes} a row"] = acceleration_kernel(terms, True, False, lanes)
            if tension:
                kernels[f"normals, {lanes} a row"] = normals_kernel(False, lanes)
    kernels["dfsph density and factor"] = dfsph.density_factor_kernel(True, False)
    kernels["dfsph residual"] = dfsph.residual_kernel(False, True, False)
    kernels["dfsph pressure change"] = dfsph.pressure_change_kernel(True, False)
    return kernels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ptxas", default=shutil.which("ptxas") or "ptxas")
    parser.add_argument("--out", default=None, help="folder for the PTX (default: a temporary one)")
    args = parser.parse_args()
    wp.config.quiet = True
    wp.init()
    out = Path(args.out or tempfile.mkdtemp())
    print(f"warp {wp.__version__}, sm_90 PTX by NVRTC, {args.ptxas}")
    print("| pass | registers | spill stores (B) |\n| --- | ---: | ---: |")
    for name, kernel in passes().items():
        folder = out / re.sub(r"\W+", "_", name)
        wp.compile_aot_module(kernel.module, arch=90, module_dir=folder, use_ptx=True)
        ptx = next(folder.glob("*.ptx")).read_text()
        version = subprocess.run([args.ptxas, "--version"], capture_output=True, text=True).stdout
        isa = re.search(r"release (\d+)\.(\d+)", version)
        if isa:  # ptxas of CUDA 12.x takes PTX ISA 8.x, 13.x 9.0: relabel a newer one
            ptx = re.sub(r"^\.version \S+", f".version {int(isa[1]) - 4}.{isa[2]}", ptx, count=1, flags=re.M)
        source = folder / "relabelled.ptx"
        source.write_text(ptx)
        report = subprocess.run([args.ptxas, "-arch=sm_90", "-v", str(source), "-o", "/dev/null"],
                                capture_output=True, text=True).stderr  # fmt: skip
        registers = re.search(r"Used (\d+) registers", report)
        spills = re.search(r"(\d+) bytes spill stores", report)
        print(f"| {name} | {registers[1] if registers else '?'} | {spills[1] if spills else '?'} |")


if __name__ == "__main__":
    main()
