"""fmus package."""
