; STACK_RAISED: cube0 onto cube1, which starts on cube2 (a base one cube up); a training task of the
; task mix (experiment=cubes), so stack meets bases at more than one height.
(define (problem stack_raised)
  (:domain cubes)
  (:objects gripper - gripper cube0 cube1 cube2 - block slot0 slot1 - slot)
  (:init (openGripper gripper) (onTable cube0) (onTable cube2) (onTop cube1 cube2) (lifted cube1))
  (:goal (onTop cube0 cube1)))
