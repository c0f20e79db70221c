; Abstract knowledge about gymnasium's Taxi-v4 (5x5 grid, four stands R, G, Y, B).
; One object per cell, c<row><col> (row 0 at the top, as in gymnasium's map); roads join the
; cells the taxi can drive between (the map's walls are left out), stands are the four cells
; where a passenger waits or is set down. planshape.envs.taxi writes a problem per episode.
(define (domain taxi)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates
    (taxi-at ?c - cell)
    (road ?from - cell ?to - cell)
    (stand ?c - cell)
    (passenger-at ?c - cell)
    (in-taxi))
  (:action drive
    :parameters (?from - cell ?to - cell)
    :precondition (and (taxi-at ?from) (road ?from ?to))
    :effect (and (not (taxi-at ?from)) (taxi-at ?to)))
  (:action pickup
    :parameters (?c - cell)
    :precondition (and (taxi-at ?c) (passenger-at ?c))
    :effect (and (not (passenger-at ?c)) (in-taxi)))
  (:action dropoff
    :parameters (?c - cell)
    :precondition (and (taxi-at ?c) (in-taxi) (stand ?c))
    :effect (and (not (in-taxi)) (passenger-at ?c))))
