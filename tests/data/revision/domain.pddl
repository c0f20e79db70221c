; A 1-D corridor of cells, for the knowledge-revision tests: the robot steps between adjacent cells.
(define (domain corridor-cells)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a - cell ?b - cell))
  (:action step
    :parameters (?from - cell ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
