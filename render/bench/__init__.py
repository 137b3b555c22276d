"""The bench: what accuracy costs in time and memory, measured (``bench/*.py`` and ``path-detail bench`` are
thin entry points to these modules). Every draw is timed by ``render.renderer.time_frames``.

- :mod:`.suite` ``path-detail bench``: methods × scenes × views against a converged reference, memory, the grid
  sweep, the CPU reference's time (``run_bench``, ``BenchConfig``, ``load_bench_scene``, ``pareto``);
- :mod:`.report` its markdown and plots (``write_markdown``, ``write_plots``, ``cpu_speedups``);
- :mod:`.profile` ``bench --profile``: variants stopped after each stage (``run_profile``, ``STAGES``);
- :mod:`.variants` the specialized shader against the generic one and a trivial one (``main``).
"""
