; FrozenLake 4x4: start in row 0, the goal cell is in row 3.
(define (problem lake-4x4)
  (:domain lake-rows)
  (:objects row0 row1 row2 row3 - row)
  (:init
    (at row0)
    (adjacent row0 row1) (adjacent row1 row0)
    (adjacent row1 row2) (adjacent row2 row1)
    (adjacent row2 row3) (adjacent row3 row2))
  (:goal (at row3)))
