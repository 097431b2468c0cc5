ethobt: 1
name: corridor_walk
world: {backend: corridor, start: middle, params: {length: 1.5}}
perception:
  somewhere: not at_end
  arrived: at_end
action_patterns:
  walk: {toward: {percept: corridor.x, target: 9, ahead: MOVE_F, back: BACK}}
sbms:
  walk:
    goal: arrived
    dbms:
      - {name: walk, pf: somewhere, ap: walk}
