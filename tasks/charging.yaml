# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# Battery charging: find the dock, drive onto it, stay until the battery is full.
# Run it:  ethobt run tasks/charging.yaml
ethobt: 1
name: charging
description: Find the charging dock and recharge (the second SBM of Sec. 5.5).
world: {name: charging, backend: kinematic, seed: 0, start: low_battery, max_steps: 300}
primitives_replace_defaults: true    # exactly these six, not the ten of Table 2 plus these
primitives:                    # five of Table 2, plus standing still while charging
  TURN_L:   {forward: 0,  turn: 5}
  TURN_R:   {forward: 0,  turn: -5}
  MOVE_FFL: {forward: 40, turn: 5}
  MOVE_F:   {forward: 40, turn: 0}
  MOVE_FFR: {forward: 40, turn: -5}
  STAY:     {forward: 0,  turn: 0}

perception:
  dock_unseen:  not dock.seen and not docked
  dock_visible: dock.seen and not docked
  on_dock:      docked
  charged:      battery.level >= 0.98

internal_states:
  energy_need: {value: "1 - battery.level"}   # rises as the battery drains

action_patterns:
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

sbms:
  charging:
    drives: [energy_need]
    goal: charged
    explore: look_for_dock
    dbms:
      - {name: find_dock,  pf: dock_unseen,  ap: look_for_dock}
      - {name: go_to_dock, pf: dock_visible, ap: go_to_dock}
      - {name: charge,     pf: on_dock,      ap: charge}
