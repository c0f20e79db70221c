; Negative preconditions: (not (busy)). A robot that moves between rooms and carries balls: the STRIPS core the feature files vary.
(define (domain balls)
  (:requirements :strips :typing :negative-preconditions)
  (:types room ball)
  (:predicates (at ?r - room) (door ?a ?b - room) (in ?b - ball ?r - room)
               (holding ?b - ball) (busy))
  (:action move
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (door ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action pick
    :parameters (?b - ball ?r - room)
    :precondition (and (at ?r) (in ?b ?r) (not (busy)))
    :effect (and (holding ?b) (not (in ?b ?r)) (busy)))
  (:action drop
    :parameters (?b - ball ?r - room)
    :precondition (and (at ?r) (holding ?b))
    :effect (and (in ?b ?r) (not (busy)) (not (holding ?b)))))
