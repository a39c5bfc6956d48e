"""Thresholds of the cube world's state variables and success tests, in one place.

Values follow the paper (Tables I and III); where the authors' code differs, its value is noted.
Heights are above the tray floor (world z = 0). Units SI.
"""
# openGripper: the last gripper action opens (ManiSkill convention: +1 open, -1 close).
GRIPPER_OPEN_ACTION = 0.0            # open iff last gripper action > this (code: < 0 opens, other sign)
# graspable: TCP-cube distance and both fingers open far enough to hold the cube between them.
GRASP_DISTANCE = 0.01                # paper 0.01 m
GRASP_MIN_OPENING = 0.4              # code: both finger openings > 0.4 of full
GRIP_OK = (0.4, 0.7)                 # code: "grip ok" finger opening band while holding a 4 cm cube
# onTable / lifted
ON_TABLE_HEIGHT = 0.01               # code: contact or bottom height < 0.01
LIFTED_HEIGHT = 0.01                 # paper: h > 0.01 m
# moving
MOVING_SPEED = 0.05                  # m/s
MOVING_MAX_ACCEL = 5.0               # m/s^2
# above
ABOVE_XY = 0.01                      # code: xy distance < 0.01 (paper: "aligned")
ABOVE_DZ = 0.05                      # paper: height difference > 0.05 m
# onTop: contact and height difference
ON_TOP_DZ = 0.035                    # code: dz > 0.035
ON_TOP_XY = 0.02                     # rlops: centre inside the base's top face half-width
# inSlot / seated
SLOT_XY = 0.003                      # paper: block-slot distance < 0.003 m
SEAT_BOTTOM = 0.001                  # lowest corner within 1 mm of the slot floor
SEAT_TILT_DEG = 2.0
# success tests of Table III
REACH_DISTANCE = 0.02
LIFT_HEIGHT = 0.04
TASK_HOLD_STEPS = 10                 # the whole task must hold for 0.5 s at 20 Hz to end an episode
# physics blow-up: nothing in the tray moves this fast or gets this far but a solver failure;
# the env truncates the episode there (flag ``physics_blowup``) and the collector resets it
BLOWUP_SPEED = 10.0                  # m/s, a cube or the TCP
BLOWUP_DISTANCE = 1.0                # m from the tray's centre
