"""Layer 3: per-tick traces (docs/trace-format.md): the line shapes (:mod:`.records`), written
(:mod:`.writer`), read (:mod:`.reader`), queried (:mod:`.query`), checked against a fresh run
(:mod:`.check`), rotated and compressed (:mod:`.files`)."""
