# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# Reach the goal that is shown with a movement imitated by an RNNPB (Park, Kim &
# Nagai, Sec. IV-B): the two-joint virtual arm starts at its initial posture; one
# SBM picks reach-A or reach-B by perception filters, and each runs the closed-loop
# movement of a trained network with the sensed joints blended in (eq. (11), a = 0.7).
#   ethobt run tasks/arm_reach.yaml --start A   (needs the "arm" world backend)
#   ethobt run tasks/arm_reach.yaml --start B
# The model is network 96 of `ethobt imitate experiment --case 1 --optimizer adam
# --networks 100 --iterations 10000` (E_goal < 0.05 on all six movements).
ethobt: 1
name: arm_reach
description: Reach goal A or B, whichever is shown, with an imitated arm movement.
world: {name: arm, backend: arm, seed: 0, start: A, max_steps: 80}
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
  # PB recognised from a demonstration when the task is loaded (eq. (10)) ...
  reach_a: {rnnpb: {model: ../demos/arm2_model.npz, demo: ../demos/A1.csv}}
  # ... or given directly: the learned PB of movement B1.
  reach_b: {rnnpb: {model: ../demos/arm2_model.npz, pb: [0.838, 0.894]}}

sbms:
  reach:
    drives: [task_urge]
    goal: arrived              # the shown goal reached: the run ends
    dbms:                      # two goal leaves, chosen by their perception filters
      - {name: reach_a, pf: goal_a_shown, ap: reach_a, next: null}
      - {name: reach_b, pf: goal_b_shown, ap: reach_b}
