"""The benchmarks simulate what they time (not how fast: speed is measured in pipelines/)."""

from pipelines.bench_wcsph import bench_size


def test_the_substep_benchmark_advances_the_clock_in_every_case():
    """Its substeps must move the particles: a frame end left at 0 gave Δt = 0 on a GPU and no
    substep at all on the CPU."""
    rows = bench_size(6, 4, "cpu")
    assert [r["case"] for r in rows] == ["free", "box", "box+tension"]
    for r in rows:
        assert r["substeps"] >= 3 * 4  # warm-up and two timed chunks
        assert r["simulated_s"] >= r["substeps"] * 1e-6  # Δt > 0 (at most 1e-4 s here)
