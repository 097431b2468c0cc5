"""Expressions of perception filters, drives and rules: the safe compiler (:mod:`.compiler`),
the positions of its errors in the source (:mod:`.source`), its function and operator tables
(:mod:`.library`) and the per-tick batch of all of a task's signals (:mod:`.signals`)."""
