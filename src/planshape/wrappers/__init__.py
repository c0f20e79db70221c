"""Gymnasium wrappers: the shaping wrapper and ``shape_env``.

Abstractions (the paper's f_abs) live in :mod:`planshape.abstraction`, below both the
wrappers and the environments; they are re-exported here for convenience.
"""

from planshape.abstraction import Abstraction, as_abstraction, from_info
from planshape.wrappers.shape_env import shape_env
from planshape.wrappers.shape_reward import AtomValidator, ShapeReward

__all__ = ["Abstraction", "AtomValidator", "ShapeReward", "as_abstraction", "from_info", "shape_env"]
