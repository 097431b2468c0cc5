"""Layer 1: the task DSL: models, YAML, expressions, the kinds' registry and contracts,
checks and the generated docs."""
