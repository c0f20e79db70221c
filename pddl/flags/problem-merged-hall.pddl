; Flag maze, "wrong sequence" (Grzes & Kudenko, Section VII-B4): hallA and hallB merged
; into one area, hall (world: domains/flag_maze/merged-hall.map). The doors of both old
; halls are now doors of hall; roomA had one door to each hall, now two doors to hall.
(define (problem flags-merged-hall)
  (:domain flags)
  (:objects
    hall roomA roomB roomC roomD roomE - area
    flagA flagB flagC flagD flagE flagF - flag)
  (:init
    (robot-in hall)
    (next-to hall roomA) (next-to roomA hall)
    (next-to hall roomB) (next-to roomB hall)
    (next-to hall roomC) (next-to roomC hall)
    (next-to hall roomD) (next-to roomD hall)
    (next-to roomC roomE) (next-to roomE roomC)
    (flag-in flagA roomA) (flag-in flagB roomB) (flag-in flagC roomC)
    (flag-in flagD roomD) (flag-in flagE roomE) (flag-in flagF roomE))
  (:goal (and
    (robot-in roomD)
    (taken flagA) (taken flagB) (taken flagC)
    (taken flagD) (taken flagE) (taken flagF))))
