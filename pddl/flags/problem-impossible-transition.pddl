; Flag maze, "plan assumes impossible transition" (Grzes & Kudenko, Section VII-B2):
; the correct knowledge plus a door roomE-roomB (next-to both ways) that the world
; (domains/flag_maze/correct.map) does not have.
(define (problem flags-impossible-transition)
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
    ; the door the world lacks
    (next-to roomE roomB) (next-to roomB roomE)
    (flag-in flagA roomA) (flag-in flagB roomB) (flag-in flagC roomC)
    (flag-in flagD roomD) (flag-in flagE roomE) (flag-in flagF roomE))
  (:goal (and
    (robot-in roomD)
    (taken flagA) (taken flagB) (taken flagC)
    (taken flagD) (taken flagE) (taken flagF))))
