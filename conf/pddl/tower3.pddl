; TOWER3: cube0 on cube1 on cube2.
(define (problem tower3)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 cube2 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube1) (onTable cube2))
  (:goal (and (onTop cube0 cube1) (onTop cube1 cube2))))
