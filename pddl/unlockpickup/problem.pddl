; Every MiniGrid UnlockPickup layout: the agent and the key start in the left room, a locked
; door joins it to the right room, which holds the box to pick up.
(define (problem unlockpickup)
  (:domain unlockpickup)
  (:objects keyroom boxroom - room)
  (:init
    (agent-in keyroom)
    (key-in keyroom)
    (box-in boxroom)
    (hand-empty)
    (door-between keyroom boxroom)
    (door-between boxroom keyroom))
  (:goal (has-box)))
