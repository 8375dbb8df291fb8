"""The planner's hot path as numba kernels: banded spline solves, piece peaks, time scaling, the PTP quintic.

Why compiled: a re-plan is a few hundred tiny array operations, and at this size numpy's fixed cost per call
(not arithmetic) set the planning time. These kernels are plain loops over knots and joints (nopython, no
Python objects per joint or knot), cached on disk (:mod:`.jit`), and return status codes that the Python
wrappers in ``trajectory/`` turn into the project's exceptions. The numpy planner they replaced is frozen in
``tests/trajectory/numpy_planner`` as their oracle.
"""
