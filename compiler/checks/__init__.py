"""mplan package."""
