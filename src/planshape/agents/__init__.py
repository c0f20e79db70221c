"""Tabular learners (SARSA, Dyna-Q) and a generic gymnasium training loop."""

from planshape.agents.common import (
    DEFAULT_ALPHA,
    DEFAULT_EPS_END,
    DEFAULT_EPS_START,
    DEFAULT_GAMMA,
    TIE_BREAKS,
    EpsilonGreedyLearner,
    TabularAgent,
    TrainResult,
    epsilon_array,
    epsilon_greedy,
    greedy_action,
    linear_epsilon,
    train,
)
from planshape.agents.dyna_q import DEFAULT_PLANNING_STEPS, DynaQ
from planshape.agents.sarsa import Sarsa

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_EPS_END",
    "DEFAULT_EPS_START",
    "DEFAULT_GAMMA",
    "DEFAULT_PLANNING_STEPS",
    "DynaQ",
    "TIE_BREAKS",
    "EpsilonGreedyLearner",
    "Sarsa",
    "TabularAgent",
    "TrainResult",
    "epsilon_array",
    "epsilon_greedy",
    "greedy_action",
    "linear_epsilon",
    "train",
]
