"""The planner in numpy as it stood before the compiled kernels (main at f56aefa, 2026-12-16), frozen as their
oracle: ``tests/trajectory/test_compiled_planner.py`` checks the compiled plans against it to 1e-9 and
``scripts/bench_plan.py`` times both side by side. Do not optimise or fix it; it is the record."""
