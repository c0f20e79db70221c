; The flag-collection domain of Grzes & Kudenko, "Plan-based reward shaping for
; reinforcement learning", Section VI-C: the two STRIPS operators TAKE and MOVE.
(define (domain flags)
  (:requirements :strips :typing)
  (:types area flag)
  (:predicates
    (robot-in ?a - area)
    (next-to ?from - area ?to - area)
    (flag-in ?f - flag ?a - area)
    (taken ?f - flag))

  (:action take
    :parameters (?f - flag ?a - area)
    :precondition (and (flag-in ?f ?a) (robot-in ?a))
    :effect (and (not (flag-in ?f ?a)) (taken ?f)))

  (:action move
    :parameters (?from - area ?to - area)
    :precondition (and (robot-in ?from) (next-to ?from ?to))
    :effect (and (not (robot-in ?from)) (robot-in ?to))))
