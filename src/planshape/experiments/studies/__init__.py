"""Studies beyond the paper: planner comparison, learning evaluation, scaling, benchmarks, calibration."""
