; Flag maze, "missing goal conditions" (Grzes & Kudenko, Section VII-B3): the correct
; knowledge, but the goal does not ask for taken(flagB). Flag B is still in the world
; and in the initial state (flag-in flagB roomB), so a planner may still take it but
; has no reason to.
(define (problem flags-missing-goal)
  (:domain flags)
  (:objects
    hallA hallB roomA roomB roomC roomD roomE - area
    flagA flagB flagC flagD flagE flagF - flag)
  (:init
    (robot-in hallA)
    (next-to hallA hallB) (next-to hallB hallA)
    (next-to hallB roomC) (next-to roomC hallB)
    (next-to roomC roomE) (next-to roomE roomC)
    (next-to hallB roomB) (next-to roomB hallB)
    (next-to hallB roomA) (next-to roomA hallB)
    (next-to roomA hallA) (next-to hallA roomA)
    (next-to hallA roomD) (next-to roomD hallA)
    (flag-in flagA roomA) (flag-in flagB roomB) (flag-in flagC roomC)
    (flag-in flagD roomD) (flag-in flagE roomE) (flag-in flagF roomE))
  (:goal (and
    (robot-in roomD)
    (taken flagA) (taken flagC)
    (taken flagD) (taken flagE) (taken flagF))))
