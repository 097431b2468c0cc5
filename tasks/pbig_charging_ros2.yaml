# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# PBIG and battery charging competing through the battery drive (Sec. 5.5 of the
# ASM paper, Fig. 15): the robot interrupts the box task to recharge, then goes
# back to pushing.
# This is tasks/pbig_charging.yaml over ROS 2: only the world block differs. In one shell:
#   ethobt ros2 sim --start low_battery
# and in another:   ethobt run tasks/pbig_charging_ros2.yaml
ethobt: 1
name: pbig_charging
description: Two SBMs, PBIG (constant urge) and charging (need rises as the battery drains).
world:
  name: pbig_charging
  backend: ros2              # the robot (or `ethobt ros2 sim --start docked`) over ROS 2
  max_steps: 600
  params: {rate: 10}         # ticks per second on the ROS clock (docs/ros2.md)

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
  nothing_seen: not box.seen and not goal.seen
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
    dbms:                      # dynamic behavioural motivations, first -> goal
      - {name: search,      pf: nothing_seen, ap: search}
      - {name: move_to_box, pf: box_far,      ap: move_to_box}
      - {name: turn,        pf: box_close,    ap: turn}
      - {name: push,        pf: lined_up,     ap: push}
  charging:
    drives: [energy_need]
    perception: [charging_now]
    goal: charged
    terminal: false            # a full battery hands control back to PBIG
    explore: look_for_dock
    dbms:
      - {name: find_dock,  pf: dock_unseen,  ap: look_for_dock}
      - {name: go_to_dock, pf: dock_visible, ap: go_to_dock}
      - {name: charge,     pf: on_dock,      ap: charge}
