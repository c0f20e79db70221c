"""Experiments: the compiled engine, the reproduction's configs, runner, report and plots.

Submodules are imported on demand (``from planshape.experiments.runner import run_configs``)
so that importing the package does not load numba or matplotlib.
"""
