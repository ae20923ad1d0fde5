"""Firmware tools: Cortex-M4F builds and QEMU runs, target report, stack analysis."""
