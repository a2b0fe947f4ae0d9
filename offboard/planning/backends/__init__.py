"""Solver backends: each turns a `ConeProgram` into a `ConeSolution`."""
