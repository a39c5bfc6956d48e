; Lamps on a line: walk to a lamp, then switch it on.
(define (domain lamps)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions)
  (:types lamp)
  (:predicates (near ?l - lamp) (lit ?l - lamp))
  (:action approach
    :parameters (?l - lamp)
    :precondition (and (not (near ?l)) (not (lit ?l))
                       (forall (?m - lamp) (or (lit ?m) (not (near ?m)))))   ; finish the lamp you are at
    :effect (near ?l))
  (:action switch
    :parameters (?l - lamp)
    :precondition (and (near ?l) (not (lit ?l)))
    :effect (lit ?l)))
