"""Gymnasium wrappers: abstractions and the shaping wrapper."""

from planshape.wrappers.abstraction import Abstraction, as_abstraction, from_info
from planshape.wrappers.shape_env import shape_env
from planshape.wrappers.shape_reward import AtomValidator, ShapeReward

__all__ = ["Abstraction", "AtomValidator", "ShapeReward", "as_abstraction", "from_info", "shape_env"]
