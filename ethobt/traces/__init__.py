"""Layer 3: per-tick traces (docs/trace-format.md): the line shapes (:mod:`.records`), written
(:mod:`.writer`), validated (:mod:`.models`), read (:mod:`.reader`) and held compressed
(:mod:`.store`), queried (:mod:`.query`), checked against a fresh run
(:mod:`.check`), rotated and compressed (:mod:`.files`)."""
