"""Layer 2: the engine: eqs. (1)-(5), action patterns, the tick loop, observers."""
