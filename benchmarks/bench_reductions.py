"""Benchmark: the per-substep maximum reductions (|v|²max, |a|²max) on a GPU, ways side by side.

Each substep's time step needs the largest speed and acceleration of all particles. Written with
``wp.atomic_max`` to one address after a plain read, every thread of the first wave of blocks reads
the cleared value and goes to the atomic (a compare-and-swap loop for floats) on the same address.
This times, per N: a pass that only writes its value (the floor), that pass plus the one-address
maximum, plus the maximum into stripes on separate cache lines reduced by one thread after, and
plus a block-wide tile maximum with one atomic a block.

    python -m benchmarks.bench_reductions --device cuda:0 --sizes 100000 1000000 10000000
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp

BLOCK = 256
STRIPES = 64
LINE = 32  # floats in a 128-byte line


@wp.func
def record_max(out: wp.array(dtype=float), slot: int, value: float):
    if value > out[slot]:
        wp.atomic_max(out, slot, value)


@wp.kernel(enable_backward=False)
def write_only(v: wp.array(dtype=wp.vec3), speed2: wp.array(dtype=float)):
    i = wp.tid()
    vi = v[i]
    speed2[i] = wp.dot(vi, vi)


@wp.kernel(enable_backward=False)
def striped(v: wp.array(dtype=wp.vec3), stripes: int, speed2: wp.array(dtype=float), out: wp.array(dtype=float)):
    """|v|² of each particle, and its maximum into one of ``stripes`` addresses a line apart (one:
    the library's way before the tile maximum)."""
    i = wp.tid()
    vi = v[i]
    s = wp.dot(vi, vi)
    speed2[i] = s
    record_max(out, (i % stripes) * LINE, s)


@wp.kernel(enable_backward=False)
def reduce_stripes(out: wp.array(dtype=float), total: wp.array(dtype=float)):
    m = float(0.0)
    for k in range(STRIPES):
        m = wp.max(m, out[k * LINE])
        out[k * LINE] = 0.0
    total[0] = m


@wp.kernel(enable_backward=False)
def block_tile(v: wp.array(dtype=wp.vec3), n: int, speed2: wp.array(dtype=float), out: wp.array(dtype=float)):
    i = wp.tid()
    s = float(0.0)
    if i < n:
        vi = v[i]
        s = wp.dot(vi, vi)
        speed2[i] = s
    m = wp.tile_max(wp.tile(s))
    if i % wp.block_dim() == 0:  # one thread a block (the CPU runs blocks of one)
        record_max(out, 0, m[0])


def timed(fn, device, repeats: int = 50) -> float:
    fn()
    wp.synchronize_device(device)
    with wp.ScopedTimer("t", print=False, synchronize=True) as timer:
        for _ in range(repeats):
            fn()
    return timer.elapsed / repeats  # ms


def bench_size(n: int, device, rng) -> str:
    """One table row: ms a pass for each way, and whether their maxima agree."""
    with wp.ScopedDevice(device):
        v_host = rng.normal(size=(n, 3)).astype(np.float32)
        v = wp.array(v_host, dtype=wp.vec3)
        speed2 = wp.zeros(n, dtype=float)
        out = wp.zeros(STRIPES * LINE, dtype=float)
        total = wp.zeros(1, dtype=float)

        def cleared(kernel, dim, inputs):
            def run():
                out.zero_()
                wp.launch(kernel, dim, inputs=inputs, block_dim=BLOCK)

            return run

        def stripes_run():
            wp.launch(striped, n, inputs=(v, STRIPES, speed2, out), block_dim=BLOCK)
            wp.launch(reduce_stripes, 1, inputs=(out, total))

        floor = timed(cleared(write_only, n, (v, speed2)), device)
        one = timed(cleared(striped, n, (v, 1, speed2, out)), device)
        agree = [float(out.numpy()[0])]
        stripe = timed(stripes_run, device)
        agree.append(float(total.numpy()[0]))
        tile = timed(cleared(block_tile, -(-n // BLOCK) * BLOCK, (v, n, speed2, out)), device)
        agree.append(float(out.numpy()[0]))
    expected = float((v_host * v_host).sum(axis=1).max())
    ok = all(abs(a - expected) <= 1e-6 * expected for a in agree)
    return f"| {device.name} | {n:,} | {floor:.4f} | {one:.4f} | {stripe:.4f} | {tile:.4f} | {ok} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    args = parser.parse_args()
    device = wp.get_device(args.device)
    rng = np.random.default_rng(0)
    print("| device | N | write only ms | + one address | + stripes | + tile a block | max agrees |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for n in args.sizes:
        print(bench_size(n, device, rng))


if __name__ == "__main__":
    main()
