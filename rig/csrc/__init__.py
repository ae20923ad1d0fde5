"""C sources of the independent truth plant (package data)."""
