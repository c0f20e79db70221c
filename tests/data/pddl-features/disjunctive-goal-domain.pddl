; A robot that moves between rooms and carries balls: the STRIPS core the feature files vary.
(define (domain balls)
  (:requirements :strips :typing :disjunctive-preconditions)
  (:types room ball)
  (:predicates (at ?r - room) (door ?a ?b - room) (in ?b - ball ?r - room)
               (holding ?b - ball) (free))
  (:action move
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (door ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action pick
    :parameters (?b - ball ?r - room)
    :precondition (and (at ?r) (in ?b ?r) (free))
    :effect (and (holding ?b) (not (in ?b ?r)) (not (free))))
  (:action drop
    :parameters (?b - ball ?r - room)
    :precondition (and (at ?r) (holding ?b))
    :effect (and (in ?b ?r) (free) (not (holding ?b)))))
