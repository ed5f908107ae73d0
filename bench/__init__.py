"""Benchmarks that print figures and ratios measured side by side in one run."""

#: every benchmark, in the order ``python -m bench`` runs them
MODULES = ["bench.bench_foundation", "bench.bench_plans", "bench.bench_page", "bench.bench_browser",
           "bench.bench_dynamics",
           "bench.bench_pso",
           "bench.bench_stream", "bench.bench_ankle", "bench.bench_sim", "bench.bench_bounds",
           "bench.bench_ros2", "bench.bench_playback", "bench.bench_runs", "bench.bench_timing"]
