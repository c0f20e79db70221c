"""MiniGrid knowledge: abstractions for DoorKey and UnlockPickup and their shaped envs.

The PDDL lives in ``pddl/doorkey/`` and ``pddl/unlockpickup/``; one problem file covers
every layout of a task, because the abstract states name rooms and objects, not cells.
Each abstraction is an :class:`~planshape.abstraction.Abstraction` whose function takes
``(observation, info, env)`` and reads the unwrapped MiniGrid env (``env.agent_pos``,
``env.front_pos``, ``env.carrying``, the door's ``is_open``), not the observation, so it does
not matter what the agent sees.

The rooms: the wall that holds the door splits the grid at the door's column; a cell left of
it (or the doorway itself) is in ``keyroom``, a cell right of it in ``goalroom`` (DoorKey) or
``boxroom`` (UnlockPickup). "Facing" an object means it is in the cell in front of the agent,
where MiniGrid's ``pickup`` and ``toggle`` act.

Wrapper order for SB3: put :class:`~planshape.ShapeReward` directly on the MiniGrid env
(its observation is still the dict of ``image``, ``direction``, ``mission``) and the
observation wrapper (:class:`minigrid.wrappers.ImgObsWrapper` or ``FlatObsWrapper``)
outside it; :func:`make_minigrid_env` builds that stack. ``minigrid`` is imported only when
an env is made, so ``import planshape`` does not load it.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import gymnasium as gym

from planshape.abstraction import Abstraction
from planshape.errors import ConfigurationError
from planshape.resources import pddl_path

#: The predicates each abstraction reports (the static ones, door-between and goal-in, are not).
DOORKEY_PREDICATES = ("agent-in", "key-in", "facing-key", "facing-door", "has-key", "door-open", "at-goal")
UNLOCKPICKUP_PREDICATES = (
    "agent-in",
    "key-in",
    "box-in",
    "facing-key",
    "facing-door",
    "facing-box",
    "has-key",
    "has-box",
    "hand-empty",
    "door-open",
)

#: The gymnasium observation wrappers :func:`make_minigrid_env` can put outside the shaping.
OBSERVATIONS = ("image", "flat", "dict")


@dataclass
class _Layout:
    """Where a grid's objects are: found once per grid, then followed through ``cur_pos``."""

    grid: Any
    split: int  # the door's column
    door: Any
    key: Any
    box: Any
    goal: tuple[int, int] | None


# One layout per env, recomputed when the env builds a new grid (each reset does).
_LAYOUTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _layout(env: Any, task: str) -> _Layout:
    grid = env.grid
    cached = _LAYOUTS.get(env)
    if cached is not None and cached.grid is grid:
        return cached
    door = key = box = goal = None
    for i, obj in enumerate(grid.grid):
        if obj is None:
            continue
        pos = (i % grid.width, i // grid.width)
        if obj.type == "door" and door is None:
            door = obj
            door.cur_pos = pos
        elif obj.type == "key" and key is None:
            key = obj
            key.cur_pos = pos
        elif obj.type == "box" and box is None:
            box = obj
            box.cur_pos = pos
        elif obj.type == "goal":
            goal = pos
    target = getattr(env, "obj", None)  # UnlockPickup's box to pick up
    if target is not None and getattr(target, "type", None) == "box":
        box = target
    if getattr(env, "carrying", None) is not None:
        carried = env.carrying
        if carried.type == "key" and key is None:
            key = carried
        elif carried.type == "box" and box is None:
            box = carried
    missing = [name for name, obj in (("door", door), ("key", key)) if obj is None]
    if task == "unlockpickup" and box is None:
        missing.append("box")
    if task == "doorkey" and goal is None:
        missing.append("goal")
    if missing:
        raise ConfigurationError(
            f"the {task} abstraction needs a MiniGrid {task} env; {type(env).__name__} has no "
            f"{', '.join(missing)} on its grid"
        )
    layout = _Layout(grid, int(door.cur_pos[0]), door, key, box, goal)
    _LAYOUTS[env] = layout
    return layout


def _minigrid_env(env: Any, task: str) -> Any:
    base = getattr(env, "unwrapped", env)
    if not all(hasattr(base, a) for a in ("grid", "agent_pos", "front_pos", "carrying")):
        raise ConfigurationError(
            f"the {task} abstraction reads a MiniGrid env (grid, agent_pos, front_pos, carrying); "
            f"got {type(base).__name__}"
        )
    return base


def _room(x: int, split: int, second: str) -> str:
    return "keyroom" if x <= split else second


def doorkey_atoms(observation: Any, info: Any, env: Any) -> list[str]:
    """The atoms of MiniGrid DoorKey's abstract state, read from the env (any size)."""
    base = _minigrid_env(env, "doorkey")
    lay = _layout(base, "doorkey")
    ax, ay = int(base.agent_pos[0]), int(base.agent_pos[1])
    atoms = [f"agent-in({_room(ax, lay.split, 'goalroom')})"]
    front = base.grid.get(*base.front_pos)
    if base.carrying is lay.key:
        atoms.append("has-key()")
    else:
        atoms.append(f"key-in({_room(int(lay.key.cur_pos[0]), lay.split, 'goalroom')})")
        if front is lay.key:
            atoms.append("facing-key()")
    if front is lay.door:
        atoms.append("facing-door()")
    if lay.door.is_open:
        atoms.append("door-open()")
    if (ax, ay) == lay.goal:
        atoms.append("at-goal()")
    return atoms


def unlockpickup_atoms(observation: Any, info: Any, env: Any) -> list[str]:
    """The atoms of MiniGrid UnlockPickup's abstract state, read from the env."""
    base = _minigrid_env(env, "unlockpickup")
    lay = _layout(base, "unlockpickup")
    atoms = [f"agent-in({_room(int(base.agent_pos[0]), lay.split, 'boxroom')})"]
    front = base.grid.get(*base.front_pos)
    carrying = base.carrying
    for obj, name in ((lay.key, "key"), (lay.box, "box")):
        if carrying is obj:
            atoms.append(f"has-{name}()")
        else:
            atoms.append(f"{name}-in({_room(int(obj.cur_pos[0]), lay.split, 'boxroom')})")
            if front is obj:
                atoms.append(f"facing-{name}()")
    if carrying is None:
        atoms.append("hand-empty()")
    if front is lay.door:
        atoms.append("facing-door()")
    if lay.door.is_open:
        atoms.append("door-open()")
    return atoms


def doorkey_abstraction() -> Abstraction:
    """f_abs of MiniGrid DoorKey (:data:`DOORKEY_PREDICATES`), for ``pddl/doorkey/``."""
    return Abstraction(doorkey_atoms, predicates=DOORKEY_PREDICATES, name="doorkey")


def unlockpickup_abstraction() -> Abstraction:
    """f_abs of MiniGrid UnlockPickup (:data:`UNLOCKPICKUP_PREDICATES`), for ``pddl/unlockpickup/``."""
    return Abstraction(unlockpickup_atoms, predicates=UNLOCKPICKUP_PREDICATES, name="unlockpickup")


@dataclass(frozen=True)
class MiniGridKnowledge:
    """A MiniGrid task's PDDL and abstraction.

    Attributes:
        name: the task (``"doorkey"``, ``"unlockpickup"``).
        domain: the PDDL domain file.
        problem: the PDDL problem file.
        abstraction: a factory of the task's :class:`~planshape.abstraction.Abstraction`.
        env_prefix: the gymnasium ids it fits start with this.
    """

    name: str
    domain: str
    problem: str
    abstraction: Callable[[], Abstraction]
    env_prefix: str


KNOWLEDGE: dict[str, MiniGridKnowledge] = {
    "doorkey": MiniGridKnowledge(
        "doorkey", "pddl/doorkey/domain.pddl", "pddl/doorkey/problem.pddl", doorkey_abstraction, "MiniGrid-DoorKey-"
    ),
    "unlockpickup": MiniGridKnowledge(
        "unlockpickup",
        "pddl/unlockpickup/domain.pddl",
        "pddl/unlockpickup/problem.pddl",
        unlockpickup_abstraction,
        "MiniGrid-UnlockPickup-",
    ),
}


def knowledge_for(env_id: str) -> MiniGridKnowledge:
    """The knowledge of a MiniGrid env id, e.g. ``"MiniGrid-DoorKey-8x8-v0"`` -> doorkey."""
    for k in KNOWLEDGE.values():
        if env_id.startswith(k.env_prefix):
            return k
    known = ", ".join(f"{k.env_prefix}*" for k in KNOWLEDGE.values())
    raise ConfigurationError(f"planshape has no MiniGrid knowledge for {env_id!r}; it has: {known}")


@cache
def knowledge_plan(name: str, planner: str = "fast-downward-opt") -> tuple[Any, Any]:
    """``(task, plan)`` of a MiniGrid task's PDDL (planned once per process and planner)."""
    from planshape.planning import load_task, solve

    k = KNOWLEDGE[name]
    task = load_task(pddl_path(k.domain.removeprefix("pddl/")), pddl_path(k.problem.removeprefix("pddl/")))
    return task, solve(task, planner)


def make_minigrid_env(
    env_id: str,
    *,
    potential: str | None = "plan",
    gamma: float = 0.99,
    observation: str = "image",
    scale: float | str = "auto",
    planner: str = "fast-downward-opt",
    wrap_inner: Callable[[gym.Env], gym.Env] | None = None,
    **make_kwargs: Any,
) -> gym.Env:
    """A MiniGrid env, shaped with its plan knowledge, with an observation wrapper outside.

    The stack is ``gym.make(env_id)`` -> ``wrap_inner`` (e.g. a ``Monitor`` that records the
    env's own returns) -> :class:`~planshape.ShapeReward` (when ``potential`` is given) ->
    the observation wrapper. Each call builds its own potential, so each env of a vectorised
    env keeps its own Fig. 1 memory; the plan is computed once per process.

    Args:
        env_id: a MiniGrid id with knowledge in :data:`KNOWLEDGE` (``MiniGrid-DoorKey-*``,
            ``MiniGrid-UnlockPickup-*``).
        potential: a name from :data:`planshape.potentials.POTENTIALS`, or ``None`` for the
            unshaped env.
        gamma: the learner's discount.
        observation: ``"image"`` (``ImgObsWrapper``: the 7x7x3 egocentric view), ``"flat"``
            (``FlatObsWrapper``: the view and the mission) or ``"dict"`` (no wrapper).
        scale: ω; ``"auto"`` makes the whole plan worth MiniGrid's maximum return, 1.
        planner: the planner backend.
        wrap_inner: applied to the raw env before the shaping.
        **make_kwargs: passed to ``gymnasium.make`` (e.g. ``max_steps``).
    """
    if observation not in OBSERVATIONS:
        raise ConfigurationError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
    know = knowledge_for(env_id)
    import minigrid  # noqa: F401 - registers the MiniGrid ids
    from minigrid.wrappers import FlatObsWrapper, ImgObsWrapper

    env = gym.make(env_id, **make_kwargs)
    if wrap_inner is not None:
        env = wrap_inner(env)
    if potential is not None:
        from planshape.potentials import build_potential
        from planshape.wrappers import ShapeReward

        task, plan = knowledge_plan(know.name, planner)
        abstraction = know.abstraction()
        pot = build_potential(potential, task, plan, scale=scale, max_return=1.0, predicates=abstraction.predicates)
        env = ShapeReward(env, pot, gamma, abstraction=abstraction, task=task, plan=plan)
    if observation == "image":
        env = ImgObsWrapper(env)
    elif observation == "flat":
        env = FlatObsWrapper(env)
    return env


__all__ = [
    "DOORKEY_PREDICATES",
    "KNOWLEDGE",
    "OBSERVATIONS",
    "UNLOCKPICKUP_PREDICATES",
    "MiniGridKnowledge",
    "doorkey_abstraction",
    "doorkey_atoms",
    "knowledge_for",
    "knowledge_plan",
    "make_minigrid_env",
    "unlockpickup_abstraction",
    "unlockpickup_atoms",
]
