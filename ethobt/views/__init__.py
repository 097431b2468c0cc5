"""Layer 4: what people look at: trees, layouts, plots."""
