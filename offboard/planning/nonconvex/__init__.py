"""planning/nonconvex."""
