; INSERT: cube0 into slot0.
(define (problem insert)
  (:domain cubes)
  (:objects gripper - gripper cube0 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0))
  (:goal (inSlot cube0 slot0)))
