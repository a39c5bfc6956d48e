; Cube world of "Hierarchical Reinforcement Learning Based on Planning Operators" (Tables I, II).
; Preconditions: the blue entries of Table II are a conjunction; a red ("or") entry is an
; alternative to that conjunction. rlops adds two frame conditions the paper leaves implicit:
; a block with another block on it is not reached, grasped or lifted; the gripper reaches for one
; block on the table at a time; a slot holds one block. move has no target (its reward has none):
; "not above" means above nothing.
(define (domain cubes)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions :equality)
  (:types thing gripper - object
          block slot - thing)
  (:predicates
    (openGripper ?g - gripper)
    (graspable ?g - gripper ?b - block)
    (onTable ?b - block)
    (lifted ?b - block)
    (moving ?b - block)
    (above ?b - block ?t - thing)
    (onTop ?b1 - block ?b2 - block)
    (inSlot ?b - block ?s - slot))

  (:action open
    :parameters (?g - gripper ?b - block ?t - thing)
    :precondition (and (not (= ?b ?t)) (not (openGripper ?g))
                       (or (and (not (graspable ?g ?b)) (onTable ?b)) (above ?b ?t)))
    :effect (openGripper ?g))

  (:action close
    :parameters (?g - gripper ?b - block)
    :precondition (and (openGripper ?g) (graspable ?g ?b) (onTable ?b)
                       (forall (?x - block) (not (onTop ?x ?b))))
    :effect (not (openGripper ?g)))

  (:action reach
    :parameters (?g - gripper ?b - block)
    :precondition (and (openGripper ?g) (not (graspable ?g ?b)) (onTable ?b)
                       (forall (?x - block) (not (onTop ?x ?b)))
                       (forall (?x - block) (or (= ?x ?b) (not (graspable ?g ?x)) (not (onTable ?x)))))
    :effect (and (graspable ?g ?b) (onTable ?b)))

  (:action lift
    :parameters (?g - gripper ?b - block)
    :precondition (and (not (openGripper ?g)) (graspable ?g ?b) (onTable ?b)
                       (forall (?x - block) (not (onTop ?x ?b))))
    :effect (and (not (onTable ?b)) (lifted ?b) (not (openGripper ?g))))

  (:action move
    :parameters (?g - gripper ?b - block)
    :precondition (and (not (openGripper ?g)) (graspable ?g ?b) (not (onTable ?b)) (lifted ?b)
                       (forall (?t - thing) (not (above ?b ?t))))
    :effect (and (lifted ?b) (moving ?b) (not (openGripper ?g))))

  (:action stack
    :parameters (?g - gripper ?b - block ?t - block)
    :precondition (and (not (= ?b ?t))
                       (or (and (not (openGripper ?g)) (graspable ?g ?b) (lifted ?b) (moving ?b))
                           (above ?b ?t)))
    :effect (and (not (onTable ?b)) (onTop ?b ?t) (openGripper ?g)))

  (:action insert
    :parameters (?g - gripper ?b - block ?s - slot)
    :precondition (and (forall (?x - block) (not (inSlot ?x ?s)))
                       (or (and (not (openGripper ?g)) (graspable ?g ?b) (lifted ?b) (not (inSlot ?b ?s)))
                           (above ?b ?s)))
    :effect (and (not (onTable ?b)) (inSlot ?b ?s) (openGripper ?g))))
