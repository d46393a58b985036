"""Harnesses for tests and benchmarks: synthetic views of the board and the perception fault
matrix. Production code never imports this package (tests/test_layering.py)."""
