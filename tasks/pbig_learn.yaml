# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# PBIG with action patterns to learn (Sec. 5.4 of the ASM paper). The hand-coded
# APs below are the starting point; `ethobt learn` replaces one of them by a
# learned policy table over the Fig. 11 state:
#   ethobt learn tasks/pbig_learn.yaml --ap move_to_box   # until every start succeeds
#   ethobt run tasks/pbig_learn.yaml --start right
# (A turn or push episode starts where the hand-coded APs before it leave the robot.)
ethobt: 1                      # DSL version
name: pbig_learn
description: PBIG whose move-to-box, turn and push APs are learned by SPRL.
world:
  name: pbig
  backend: kinematic
  seed: 0
  max_steps: 300
  params: {motion_noise: 0.05, sensor_noise: 0.02}   # so that seeds differ

# Table 2 of the ASM paper: forward movement in mm, heading change in degrees.
# (Leaving this section out gives exactly these ten.)
primitives:
  TURN_L:   {forward: 0,   turn: 5}
  TURN_R:   {forward: 0,   turn: -5}
  MOVE_FL:  {forward: 20,  turn: 5}
  MOVE_FFL: {forward: 40,  turn: 5}
  MOVE_F:   {forward: 40,  turn: 0}
  MOVE_FFR: {forward: 40,  turn: -5}
  MOVE_FR:  {forward: 20,  turn: -5}
  BACK:     {forward: -40, turn: 0}
  BACK_L:   {forward: -20, turn: 5}
  BACK_R:   {forward: -20, turn: -5}

# Perception filters (PF): a degree of match >= 0 computed from percepts.
# `and` is min, `or` is max, `not` is 1 when its argument is 0; booleans are 1/0.
perception:
  nothing_seen: not box.seen and not goal.seen
  box_far:      box.seen and box.dist > 0.3
  # Near the box but not yet behind it as seen from the goal: circle around it.
  box_close:    box.dist <= 0.3 and (abs(wrap(box.bearing - goal.bearing)) > 10 or abs(box.bearing) >= 20)
  lined_up:     box.dist <= 0.3 and abs(wrap(box.bearing - goal.bearing)) <= 10 and abs(box.bearing) < 20
  box_in_goal:  box_in_goal

internal_states:               # drives (V_IS of eq. (5))
  task_urge: {value: 0.3}      # a constant urge to do the task

# Fig. 11 of the ASM paper: state = <alpha, beta, gamma, delta>; a feature's index is
# the number of bin edges its value reaches. alpha and beta are the paper's; gamma
# (the box's bearing) and delta (its distance) are our bins, see docs/learning.md.
state_encoders:
  fig11:
    - {name: alpha, value: "0 if abs(wrap(box.bearing - goal.bearing)) < 10 else (1 if wrap(box.bearing - goal.bearing) > 0 else 2)", bins: [0.5, 1.5]}
    - {name: beta,  value: "abs(wrap(box.bearing - goal.bearing))", bins: [10, 70, 120]}
    - {name: gamma, value: box.bearing, bins: [-100, -80, -30, -10, -3, 3, 10, 30, 80, 100]}
    - {name: delta, value: box.dist,    bins: [0.3, 0.5, 0.8]}

action_patterns:               # each yields one primitive per tick
  search: {repeat: [TURN_L]}
  move_to_box:
    rules:                     # first matching rule wins
      - {if: "box.dist >= 10",    do: TURN_L}    # never seen yet: look around
      - {if: "box.bearing > 30",  do: TURN_L}    # far off to the side: turn on the spot
      - {if: "box.bearing < -30", do: TURN_R}
      - {if: "box.bearing > 5",  do: MOVE_FFL}
      - {if: "box.bearing < -5", do: MOVE_FFR}
      - {do: MOVE_F}
  turn:
    rules:
      # Behind the box already: turn on the spot to face it.
      - {if: "abs(wrap(box.bearing - goal.bearing)) <= 8 and box.bearing > 0", do: TURN_L}
      - {if: "abs(wrap(box.bearing - goal.bearing)) <= 8", do: TURN_R}
      # Goal left of the box: circle counter-clockwise with the box on the left.
      - {if: "wrap(box.bearing - goal.bearing) < 0 and box.bearing < 80", do: TURN_R}
      - {if: "wrap(box.bearing - goal.bearing) < 0 and box.bearing > 100", do: TURN_L}
      - {if: "wrap(box.bearing - goal.bearing) < 0", do: MOVE_FL}
      # Goal right of the box: circle clockwise with the box on the right.
      - {if: "box.bearing > -80", do: TURN_L}
      - {if: "box.bearing < -100", do: TURN_R}
      - {do: MOVE_FR}
  push:
    # Keep the box ahead, offset against its error towards the goal: hitting the box
    # right of centre turns its path left, and vice versa.
    rules:
      - {if: "box.bearing + wrap(box.bearing - goal.bearing) > 3",  do: MOVE_FFL}
      - {if: "box.bearing + wrap(box.bearing - goal.bearing) < -3", do: MOVE_FFR}
      - {do: MOVE_F}

sbms:                          # static behavioural motivations = tasks
  pbig:
    drives: [task_urge]        # sum of V_IS in eq. (5)
    effect_gain: 0.1           # effect_DBM = effect_gain * max_i V_DBM_i
    goal: box_in_goal          # reaching it ends the run
    explore: search            # runs when no DBM is active (Fig. 5)
    dbms:                      # dynamic behavioural motivations, first -> goal
      - {name: search,      pf: nothing_seen, ap: search}
      - {name: move_to_box, pf: box_far,      ap: move_to_box}
      - {name: turn,        pf: box_close,    ap: turn}
      - {name: push,        pf: lined_up,     ap: push}

learning:                      # SPRL of Fig. 6 with the parameters of Sec. 5.4
  method: sprl
  alpha: 0.8
  gamma: 0.8
  eta: 0.2
  episodes: 200                # budget; learning stops once the policy reaches the subgoal from every start
  max_steps: 300               # time bound of one episode (primitives)
  check_seeds: 8               # world seeds per start of the stopping rule (the world is noisy)
  hold: 10                     # keep a chosen primitive until the Fig. 11 state changes (<= 10)
  exploration: {kind: softmax, temperature: 0.1}
