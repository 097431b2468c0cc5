# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# PBIG and battery charging with action patterns but no DBMs (Sec. 5.5 of the ASM
# paper, Fig. 16(a)). `ethobt learn` learns each SBM's DBM sequence by SPRL and
# writes the DBMs of Fig. 8 into `dbms:` below (Fig. 16(b)); then `ethobt run`
# performs both tasks by exploiting them:
#   ethobt learn tasks/pbig_charging_learn.yaml --sbm pbig
#   ethobt learn tasks/pbig_charging_learn.yaml --sbm charging
#   ethobt run tasks/pbig_charging_learn.yaml
ethobt: 1
name: pbig_charging_learn
description: PBIG and charging SBMs whose DBM sequences are learned (Fig. 16).
world: {name: pbig_charging, backend: kinematic, seed: 0, max_steps: 600}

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
  STAY:     {forward: 0,   turn: 0}    # stand still (charging)

# Perception filters (PF): a degree of match >= 0 computed from percepts.
# `and` is min, `or` is max, `not` is 1 when its argument is 0; booleans are 1/0.
perception:
  # the states of DBM learning: exactly one of these four is active at any time
  box_unseen:   not box.seen and box.dist > 0.3
  box_far:      box.seen and box.dist > 0.3
  # Near the box but not yet behind it as seen from the goal: circle around it.
  box_close:    box.dist <= 0.3 and (abs(wrap(box.bearing - goal.bearing)) > 10 or abs(box.bearing) >= 20)
  lined_up:     box.dist <= 0.3 and abs(wrap(box.bearing - goal.bearing)) <= 10 and abs(box.bearing) < 20
  box_in_goal:  box_in_goal
  # charging
  dock_unseen:  not dock.seen and not docked
  dock_visible: dock.seen and not docked
  on_dock:      docked
  charging_now: docked and battery.level < 0.98   # keeps the robot on the dock until full
  charged:      battery.level >= 0.98

internal_states:               # drives (V_IS of eq. (5))
  task_urge:   {value: 0.3}                 # constant urge to do the box task
  # rises from 0 at a 60 % battery to 1 at 30 %: steep, so the switch is clean
  energy_need: {value: "ramp(battery.level, 0.6, 0.3)"}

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

  look_for_dock:
    rules:                     # turn towards where the dock was last seen, if ever
      - {if: "dock.dist < 10 and dock.bearing < 0", do: TURN_R}
      - {do: TURN_L}
  go_to_dock:
    rules:
      - {if: "dock.bearing > 5",  do: MOVE_FFL}
      - {if: "dock.bearing < -5", do: MOVE_FFR}
      - {do: MOVE_F}
  charge: {repeat: [STAY]}     # consummatory: the world charges a docked robot

# Two SBMs compete through eq. (5). PBIG: 0.3 + 0.1 * max V_DBM. Charging:
# energy_need + charging_now + 0.1 * max V_DBM, so it wins once the battery is
# below about 0.5 and, once docked, holds on until the battery is full.
sbms:                          # static behavioural motivations = tasks
  pbig:
    drives: [task_urge]        # sum of V_IS in eq. (5)
    effect_gain: 0.1           # effect_DBM = effect_gain * max_i V_DBM_i
    goal: box_in_goal          # reaching it ends the run
    explore: search            # runs when no DBM is active (Fig. 5)
    learn:                     # Sec. 5.5: state = which of these PFs are active
      pfs: [box_unseen, box_far, box_close, lined_up]
      aps: [search, move_to_box, turn, push]
    dbms: []                   # learned
  charging:
    drives: [energy_need]
    perception: [charging_now]
    goal: charged
    terminal: false            # a full battery hands control back to PBIG
    explore: look_for_dock
    learn:
      pfs: [dock_unseen, dock_visible, on_dock]
      aps: [look_for_dock, go_to_dock, charge]
      starts: [low_battery]    # a full battery would end every episode at once
    dbms: []                   # learned

learning:                      # SPRL of Fig. 6, Sec. 5.4 parameters
  method: sprl
  alpha: 0.8
  gamma: 0.8
  eta: 0.2
  threshold: 0.8               # v_LTM a tuple needs to become a DBM (Fig. 8)
  episodes: 200                # budget; learning stops once the learned behaviour reaches its goal from every start
  max_steps: 600               # primitives per episode
  ap_max_steps: 40             # primitives one AP may run before the learner chooses again
  exploration: {kind: softmax, temperature: 0.05}
