"""The sun-vector procedure."""
