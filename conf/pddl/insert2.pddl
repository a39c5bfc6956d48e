; INSERT2: both cubes into both slots.
(define (problem insert2)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1))
  (:goal (and (inSlot cube0 slot0) (inSlot cube1 slot1))))
