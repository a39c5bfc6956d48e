; STACK_INSERT: cube0 on cube1 and cube2 into slot1; a training task of the task mix
; (experiment=cubes): one placement follows another, with the first one beside the arm, and the
; insert goes to the slot INSERT never uses (INSERT fills slot0 only).
(define (problem stack_insert)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 cube2 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1) (onTable cube2))
  (:goal (and (onTop cube0 cube1) (inSlot cube2 slot1))))
