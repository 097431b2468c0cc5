"""Task-file YAML: positioned loading (:mod:`.reader`), the plain document with its marks
(:mod:`.document`) and byte-exact write-back of learned nodes (:mod:`.edit`)."""
