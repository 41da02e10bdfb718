"""Pipeline stages: one module per stage with its parameters, result type and pure function."""
