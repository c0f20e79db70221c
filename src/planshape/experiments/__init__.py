"""Experiments, one package per job, over one module of statistics.

* :mod:`~planshape.experiments.stats`: the final window, means, intervals and proportions;
* :mod:`~planshape.experiments.compiled`: the numba engine for the flag maze and its tables;
* :mod:`~planshape.experiments.reproduction`: the paper's experiments (configs, runner, report, plots);
* :mod:`~planshape.experiments.studies`: planner comparison, learning evaluation, scaling,
  benchmarks and calibration.

Layering: ``stats`` < ``compiled`` < ``reproduction`` < ``studies`` (a module imports only
from its own package or an earlier one). Submodules are imported on demand
(``from planshape.experiments.reproduction.runner import run_configs``) so that importing
the package does not load numba or matplotlib.
"""
