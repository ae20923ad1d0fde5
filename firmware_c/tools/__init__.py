"""Firmware tools: processor-in-the-loop, target report, stack analysis."""
