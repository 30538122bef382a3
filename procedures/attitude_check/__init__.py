"""The attitude-check procedure."""
