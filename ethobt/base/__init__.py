"""Layer 0: errors, the one writer, bounded readers."""
