ethobt: 1
name: buggy_walk
world: {backend: buggy}
perception:
  going: not buggy.done
  done: buggy.done
action_patterns:
  go: {repeat: [MOVE_F]}
sbms:
  go:
    goal: done
    dbms:
      - {name: go, pf: going, ap: go}
