# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# arm_reach.yaml on the three-joint pybullet arm (Park, Kim & Nagai, Sec. IV-C): the same
# SBM, with movements of a network trained on the arm's four demonstrations (A1, A2, B1, B2
# of demos/arm3.csv) and the sensed joints blended in (eq. (11), a = 0.7). The arm's motors
# lag one control step and its joint sensors are noisy.
#   ethobt run tasks/arm3_reach.yaml --start A
#   ethobt run tasks/arm3_reach.yaml --start B
# The model is network 89 of the arm3 Adam run (docs/reproduction-rnnpb.md).
ethobt: 1
name: arm3_reach
description: Reach goal A or B, whichever is shown, with the three-joint pybullet arm.
world: {name: arm3, backend: arm3, seed: 0, start: A, max_steps: 80}
primitives_replace_defaults: true    # an arm has no base: HOLD only
primitives:                    # an arm has no base: a primitive holds the posture
  HOLD: {forward: 0, turn: 0}

perception:
  goal_a_shown: goal_A.visible
  goal_b_shown: goal_B.visible
  arrived:      (goal_A.visible and at_goal_A) or (goal_B.visible and at_goal_B)

internal_states:
  task_urge: {value: 0.3}

action_patterns:
  # the learned PBs of movements A1 and B1
  reach_a: {rnnpb: {model: ../demos/arm3_model.npz, pb: [0.303, 0.040]}}
  reach_b: {rnnpb: {model: ../demos/arm3_model.npz, pb: [0.604, 0.567]}}

sbms:
  reach:
    drives: [task_urge]
    goal: arrived              # the shown goal reached: the run ends
    dbms:                      # two goal leaves, chosen by their perception filters
      - {name: reach_a, pf: goal_a_shown, ap: reach_a, next: null}
      - {name: reach_b, pf: goal_b_shown, ap: reach_b}
