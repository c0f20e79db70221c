"""Shaping potentials over abstract states; :data:`POTENTIALS` names them."""

from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.goal_count import GoalCountPotential
from planshape.potentials.mdp import (
    AbstractSpace,
    MDPPathPotential,
    MDPPotential,
    MDPReturnPotential,
    enumerate_abstract_states,
    mdp_path,
)
from planshape.potentials.plan import PlanPotential
from planshape.potentials.registry import POTENTIALS, build_potential, get_potential_spec, potential_options

__all__ = [
    "POTENTIALS",
    "AbstractSpace",
    "GoalCountPotential",
    "MDPPathPotential",
    "MDPPotential",
    "MDPReturnPotential",
    "PlanPotential",
    "Potential",
    "WeightedSum",
    "build_potential",
    "enumerate_abstract_states",
    "get_potential_spec",
    "mdp_path",
    "potential_options",
]
