"""Layer 3: mapping work over shards on processes or a Ray cluster."""
