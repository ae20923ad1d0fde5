"""Bundled identification datasets (package data; see pamgen.resources)."""
