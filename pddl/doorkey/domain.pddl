; Abstract knowledge about MiniGrid DoorKey: fetch the key, unlock the door, reach the goal.
; The abstraction (planshape.envs.minigrid.doorkey_abstraction) reports agent-in, key-in,
; facing-key, has-key, facing-door, door-open and at-goal; door-between and goal-in are static.
; "facing" means the object is in the cell in front of the agent, where MiniGrid's pickup
; and toggle actions act, so each plan step is one the low-level agent can complete.
(define (domain doorkey)
  (:requirements :strips :typing)
  (:types room)
  (:predicates
    (agent-in ?r - room)
    (key-in ?r - room)
    (goal-in ?r - room)
    (door-between ?a - room ?b - room)
    (facing-key)
    (facing-door)
    (has-key)
    (door-open)
    (at-goal))
  (:action face-key
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (key-in ?r))
    :effect (and (facing-key) (not (facing-door))))
  (:action pick-up-key
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (key-in ?r) (facing-key))
    :effect (and (has-key) (not (key-in ?r)) (not (facing-key))))
  (:action face-door
    :parameters (?a - room ?b - room)
    :precondition (and (agent-in ?a) (door-between ?a ?b))
    :effect (and (facing-door) (not (facing-key))))
  (:action unlock-door
    :parameters ()
    :precondition (and (facing-door) (has-key))
    :effect (door-open))
  (:action go-through-door
    :parameters (?a - room ?b - room)
    :precondition (and (agent-in ?a) (door-between ?a ?b) (facing-door) (door-open))
    :effect (and (agent-in ?b) (not (agent-in ?a)) (not (facing-door))))
  (:action reach-goal
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (goal-in ?r))
    :effect (at-goal)))
