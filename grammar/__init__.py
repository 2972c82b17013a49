"""The .plan grammar, shipped as package data."""
