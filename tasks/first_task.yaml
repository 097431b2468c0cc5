# yaml-language-server: $schema=../schemas/ethobt.schema.json
#
# Your first task (docs/tutorial.md): drive to the centre of the arena.
#   ethobt validate tasks/first_task.yaml
#   ethobt run tasks/first_task.yaml --start right
ethobt: 1
name: to_the_centre
description: Drive to the centre of the arena (the tutorial's first task).
world: {backend: kinematic, start: left, max_steps: 100}

perception:                    # perception filters: percepts -> degree of match
  away:     hypot(robot.x, robot.y) > 0.1
  centred:  hypot(robot.x, robot.y) <= 0.1

internal_states:
  urge: {value: 0.5}           # a constant drive keeps the SBM going

action_patterns:
  steer:                       # the bearing of the centre, positive to the left
    rules:
      - {if: "wrap(atan2(0 - robot.y, 0 - robot.x) - robot.heading) > 10", do: TURN_L}
      - {if: "wrap(atan2(0 - robot.y, 0 - robot.x) - robot.heading) < -10", do: TURN_R}
      - {do: MOVE_F}

sbms:
  go_to_centre:
    drives: [urge]
    goal: centred              # reaching it ends the run
    dbms:
      - {name: drive, pf: away, ap: steer}
