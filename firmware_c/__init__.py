"""Hand-written firmware around the generated C (C sources as package data) and its tools."""
