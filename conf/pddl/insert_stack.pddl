; INSERT_STACK: cube0 into slot0, and cube1 on cube2: a stack beside a filled slot. No training task
; contains it (issue 41): STACK_INSERT stacks first and fills the other slot.
(define (problem insert_stack)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 cube2 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1) (onTable cube2))
  (:goal (and (inSlot cube0 slot0) (onTop cube1 cube2))))
