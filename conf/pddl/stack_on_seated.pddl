; STACK_ON_SEATED: cube1 into slot1, then cube0 on it: the base is a seated cube, its top 1 cm lower
; than a cube's on the tray. No training task contains it (issue 41).
(define (problem stack_on_seated)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1))
  (:goal (and (inSlot cube1 slot1) (onTop cube0 cube1))))
