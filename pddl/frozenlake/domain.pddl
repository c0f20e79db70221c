; Abstract knowledge about gymnasium's FrozenLake (4x4): the agent's row is the abstract state.
; Used by docs/shaping-a-new-environment.md and the tests.
(define (domain lake-rows)
  (:requirements :strips :typing)
  (:types row)
  (:predicates
    (at ?r - row)
    (adjacent ?from - row ?to - row))
  (:action move
    :parameters (?from - row ?to - row)
    :precondition (and (at ?from) (adjacent ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
