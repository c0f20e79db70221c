"""Shaping potentials over abstract states; :data:`POTENTIALS` names them."""

from planshape.potentials.base import ConstantPotential, OffsetPotential, Potential, WeightedSum
from planshape.potentials.episode import DEFAULT_CACHE_SIZE, EpisodeEntry, EpisodePotential, PlanStore
from planshape.potentials.goal_count import GoalCountPotential
from planshape.potentials.mdp import (
    AbstractSpace,
    MDPPathPotential,
    MDPPotential,
    MDPReturnPotential,
    MDPVIPotential,
    enumerate_abstract_states,
    mdp_path,
)
from planshape.potentials.plan import PlanPotential
from planshape.potentials.registry import (
    POTENTIALS,
    build_potential,
    get_potential_spec,
    potential_options,
    with_offset,
)

__all__ = [
    "DEFAULT_CACHE_SIZE",
    "POTENTIALS",
    "AbstractSpace",
    "ConstantPotential",
    "EpisodeEntry",
    "EpisodePotential",
    "GoalCountPotential",
    "MDPPathPotential",
    "MDPPotential",
    "MDPReturnPotential",
    "MDPVIPotential",
    "OffsetPotential",
    "PlanPotential",
    "PlanStore",
    "Potential",
    "WeightedSum",
    "build_potential",
    "enumerate_abstract_states",
    "get_potential_spec",
    "mdp_path",
    "potential_options",
    "with_offset",
]
