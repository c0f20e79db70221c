"""Gymnasium wrappers: the shaping wrapper, ``shape_env`` and shaping prepared once (``prepare_shaping``).

Abstractions (the paper's f_abs) live in :mod:`planshape.abstraction`, below both the
wrappers and the environments; they are re-exported here for convenience.
"""

from planshape.abstraction import Abstraction, as_abstraction, from_info
from planshape.wrappers.check import AbstractionReport, check_abstraction
from planshape.wrappers.prepared import PreparedShaping, prepare_shaping
from planshape.wrappers.shape_env import shape_env
from planshape.wrappers.shape_reward import AtomValidator, EnvRewardError, ResetNeededError, ShapeReward

__all__ = [
    "Abstraction",
    "AbstractionReport",
    "AtomValidator",
    "EnvRewardError",
    "PreparedShaping",
    "ResetNeededError",
    "ShapeReward",
    "as_abstraction",
    "check_abstraction",
    "from_info",
    "prepare_shaping",
    "shape_env",
]
