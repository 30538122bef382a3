"""The record procedure."""
