; STACK: cube0 on cube1.
(define (problem stack)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1))
  (:goal (onTop cube0 cube1)))
