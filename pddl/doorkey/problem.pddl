; Every MiniGrid DoorKey layout (any size): the agent and the key start left of the wall,
; a locked door joins the two rooms, the goal is in the right one.
(define (problem doorkey)
  (:domain doorkey)
  (:objects keyroom goalroom - room)
  (:init
    (agent-in keyroom)
    (key-in keyroom)
    (goal-in goalroom)
    (door-between keyroom goalroom)
    (door-between goalroom keyroom))
  (:goal (at-goal)))
