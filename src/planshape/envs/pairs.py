"""The experiments' pairs of world (a maze map) and knowledge (PDDL), Section VII of the paper.

``correct-alt1`` and ``correct-alt2`` are not the paper's: they are other reconstructions of
its Fig. 2 (which the paper only describes) with the knowledge of ``correct``, to measure how
much the results depend on where the doors sit.

This is the one place that names them; the gymnasium ids are registered from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from planshape.errors import ConfigurationError


@dataclass(frozen=True)
class Pair:
    """A world and the (possibly wrong) knowledge an agent is given about it.

    Attributes:
        name: the pair's name, e.g. ``"plan-too-long"``.
        map_name: the built-in map of the world (``domains/flag_maze/<map_name>.map``).
        domain: PDDL domain, relative to ``pddl/`` (e.g. ``"flags/domain.pddl"``).
        problem: PDDL problem, relative to ``pddl/``.
        plan_file: a fixed plan relative to ``pddl/``, or ``None`` to plan from the knowledge.
        env_id: the registered gymnasium id of the world.
        description: one line on what is wrong with the knowledge.
    """

    name: str
    map_name: str
    domain: str
    problem: str
    plan_file: str | None
    env_id: str
    description: str


_DOMAIN = "flags/domain.pddl"

PAIRS: dict[str, Pair] = {
    p.name: p
    for p in (
        Pair(
            name="correct",
            map_name="correct",
            domain=_DOMAIN,
            problem="flags/problem.pddl",
            plan_file="flags/plans/fig5.plan",
            env_id="planshape/FlagMaze-v0",
            description="The maze of Fig. 2 with correct knowledge and the optimal plan of Fig. 5.",
        ),
        Pair(
            name="correct-alt1",
            map_name="correct-alt1",
            domain=_DOMAIN,
            problem="flags/problem.pddl",
            plan_file="flags/plans/fig5.plan",
            env_id="planshape/FlagMaze-Alt1-v0",
            description="Another reconstruction of Fig. 2: correct with its doors moved along their walls.",
        ),
        Pair(
            name="correct-alt2",
            map_name="correct-alt2",
            domain=_DOMAIN,
            problem="flags/problem.pddl",
            plan_file="flags/plans/fig5.plan",
            env_id="planshape/FlagMaze-Alt2-v0",
            description="A third reconstruction of Fig. 2: correct with its doors moved along their walls.",
        ),
        Pair(
            name="plan-too-long",
            map_name="plan-too-long",
            domain=_DOMAIN,
            problem="flags/problem.pddl",
            plan_file=None,
            env_id="planshape/FlagMaze-PlanTooLong-v0",
            description="The world has a door roomB-roomE the knowledge does not know (VII-B1).",
        ),
        Pair(
            name="impossible-transition",
            map_name="correct",
            domain=_DOMAIN,
            problem="flags/problem-impossible-transition.pddl",
            plan_file=None,
            env_id="planshape/FlagMaze-ImpossibleTransition-v0",
            description="The knowledge has a door roomE-roomB the world lacks (VII-B2).",
        ),
        Pair(
            name="missing-goal",
            map_name="correct",
            domain=_DOMAIN,
            problem="flags/problem-missing-goal.pddl",
            plan_file=None,
            env_id="planshape/FlagMaze-MissingGoal-v0",
            description="The knowledge's goal lacks taken(flagB); flag B is still in the world (VII-B3).",
        ),
        Pair(
            name="wrong-sequence",
            map_name="merged-hall",
            domain=_DOMAIN,
            problem="flags/problem-merged-hall.pddl",
            plan_file="flags/plans/wrong-sequence.plan",
            env_id="planshape/FlagMaze-WrongSequence-v0",
            description="Halls merged; a valid but low-level sub-optimal plan taking B, A, C, E, F, D (VII-B4).",
        ),
    )
}


def get_pair(name: str) -> Pair:
    """The pair of that name.

    Raises:
        ConfigurationError: for an unknown name (the message lists the known ones).
    """
    try:
        return PAIRS[name]
    except (KeyError, TypeError):
        raise ConfigurationError(f"unknown pair {name!r}; known pairs: {', '.join(PAIRS)}") from None


__all__ = ["PAIRS", "Pair", "get_pair"]
