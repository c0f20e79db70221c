"""A small deterministic env written for the tests, with its PDDL description.

Cells 0..5 in a line; cells 0-2 are the "left" room, 3-5 the "right" room. A key lies in
cell 5. The episode ends when the agent enters cell 0, with reward 10 if it carries the
key, else 1. The agent starts in cell 2. Actions: 0 left, 1 right.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces

DOMAIN = """
(define (domain corridor)
  (:requirements :strips :typing)
  (:types room)
  (:predicates (in ?r - room) (door ?a - room ?b - room) (key-in ?r - room) (has-key))
  (:action go
    :parameters (?a - room ?b - room)
    :precondition (and (in ?a) (door ?a ?b))
    :effect (and (not (in ?a)) (in ?b)))
  (:action pick
    :parameters (?r - room)
    :precondition (and (in ?r) (key-in ?r))
    :effect (and (not (key-in ?r)) (has-key))))
"""

PROBLEM = """
(define (problem corridor-1)
  (:domain corridor)
  (:objects left right - room)
  (:init (in left) (door left right) (door right left) (key-in right))
  (:goal (and (in left) (has-key))))
"""

N_CELLS = 6
KEY = 5
START = 2


class Corridor(gym.Env):
    """Deterministic corridor; observation = cell * 2 + has_key."""

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = spaces.Discrete(N_CELLS * 2)
        self.action_space = spaces.Discrete(2)
        self.cell, self.key = START, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cell, self.key = START, 0
        return self.cell * 2 + self.key, {"cell": self.cell, "key": self.key}

    @staticmethod
    def transition(cell: int, key: int, action: int) -> tuple[int, int, float, bool]:
        nxt = max(0, min(N_CELLS - 1, cell + (1 if action == 1 else -1)))
        key = key or int(nxt == KEY)
        if nxt == 0:
            return nxt, key, (10.0 if key else 1.0), True
        return nxt, key, 0.0, False

    def step(self, action):
        self.cell, self.key, r, done = self.transition(self.cell, self.key, int(action))
        return self.cell * 2 + self.key, r, done, False, {"cell": self.cell, "key": self.key}


def corridor_atoms(observation, info):
    atoms = [("in", "left" if info["cell"] <= 2 else "right")]
    if info["key"]:
        atoms.append(("has-key",))
    return atoms
