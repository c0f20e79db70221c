; The world is the corridor c0-c1-c2-c3-c4 (each link both ways). The knowledge omits the link
; c2-c3 and invents a shortcut adj(c0, c4), one way.
(define (problem corridor-wrong)
  (:domain corridor-cells)
  (:objects c0 c1 c2 c3 c4 - cell)
  (:init
    (at c0)
    (adj c0 c1) (adj c1 c0)
    (adj c1 c2) (adj c2 c1)
    (adj c3 c4) (adj c4 c3)
    (adj c0 c4))
  (:goal (at c4)))
