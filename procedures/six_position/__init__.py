"""The six-position procedure."""
