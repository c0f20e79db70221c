"""Shaping potentials over abstract states."""

from planshape.potentials.base import Potential, WeightedSum
from planshape.potentials.plan import PlanPotential

__all__ = ["PlanPotential", "Potential", "WeightedSum"]
