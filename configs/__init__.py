"""Bundled configurations and example requests (package data; see pyproject.toml)."""
