; Abstract knowledge about MiniGrid UnlockPickup: the agent can carry one object, so it must
; fetch the key, unlock the door, put the key down and pick up the box in the other room.
; The abstraction (planshape.envs.minigrid.unlockpickup_abstraction) reports agent-in, key-in,
; box-in, facing-key, facing-door, facing-box, has-key, has-box, hand-empty and door-open;
; door-between is static. "facing" means the object is in the cell in front of the agent.
(define (domain unlockpickup)
  (:requirements :strips :typing)
  (:types room)
  (:predicates
    (agent-in ?r - room)
    (key-in ?r - room)
    (box-in ?r - room)
    (door-between ?a - room ?b - room)
    (facing-key)
    (facing-door)
    (facing-box)
    (has-key)
    (has-box)
    (hand-empty)
    (door-open))
  (:action face-key
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (key-in ?r))
    :effect (and (facing-key) (not (facing-door)) (not (facing-box))))
  (:action pick-up-key
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (key-in ?r) (facing-key) (hand-empty))
    :effect (and (has-key) (not (key-in ?r)) (not (facing-key)) (not (hand-empty))))
  ; MiniGrid drops into the empty cell in front, so afterwards the agent faces the key.
  (:action drop-key
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (has-key))
    :effect (and (key-in ?r) (hand-empty) (facing-key) (not (has-key)) (not (facing-door)) (not (facing-box))))
  (:action face-door
    :parameters (?a - room ?b - room)
    :precondition (and (agent-in ?a) (door-between ?a ?b))
    :effect (and (facing-door) (not (facing-key)) (not (facing-box))))
  (:action unlock-door
    :parameters ()
    :precondition (and (facing-door) (has-key))
    :effect (door-open))
  (:action go-through-door
    :parameters (?a - room ?b - room)
    :precondition (and (agent-in ?a) (door-between ?a ?b) (facing-door) (door-open))
    :effect (and (agent-in ?b) (not (agent-in ?a)) (not (facing-door))))
  (:action face-box
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (box-in ?r))
    :effect (and (facing-box) (not (facing-key)) (not (facing-door))))
  (:action pick-up-box
    :parameters (?r - room)
    :precondition (and (agent-in ?r) (box-in ?r) (facing-box) (hand-empty))
    :effect (and (has-box) (not (box-in ?r)) (not (facing-box)) (not (hand-empty)))))
