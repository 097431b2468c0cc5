"""Layer 3: per-tick traces: written, read, queried, checked."""
