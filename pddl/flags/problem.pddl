; The flag-collection maze of the paper (Section VI-C): seven areas, six flags.
; Doors hallA-hallB, hallB-roomC, roomC-roomE, hallB-roomB, hallB-roomA,
; roomA-hallA and hallA-roomD, each usable in both directions.
(define (problem flags-correct)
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
    (taken flagA) (taken flagB) (taken flagC)
    (taken flagD) (taken flagE) (taken flagF))))
