"""Helpers shared by the tests: scenes, robots and independent brute-force references."""
