"""fuzzy_ctrl package."""
