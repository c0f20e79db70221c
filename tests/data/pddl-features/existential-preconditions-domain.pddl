; An existential precondition (and a universal effect). A robot that moves between rooms and carries balls: the STRIPS core the feature files vary.
(define (domain balls)
  (:requirements :strips :typing :existential-preconditions :conditional-effects)
  (:types room ball)
  (:predicates (at ?r - room) (door ?a ?b - room) (in ?b - ball ?r - room)
               (holding ?b - ball) (free))
  (:action move
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (door ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action grab
    :parameters (?b - ball)
    :precondition (and (free) (exists (?r - room) (and (at ?r) (in ?b ?r))))
    :effect (and (holding ?b) (not (free)) (forall (?r - room) (not (in ?b ?r)))))
  (:action drop
    :parameters (?b - ball ?r - room)
    :precondition (and (at ?r) (holding ?b))
    :effect (and (in ?b ?r) (free) (not (holding ?b)))))
