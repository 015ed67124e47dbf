"""Independent pure-Python tooling for uavplan: verifier, baselines, bounds.

Nothing in this package imports the planner (``uavplan._core``); it exists to
check the planner's output and to compare it with the paper's method.
"""
