"""Shared numerics: polygons, mean value coordinates, sparse least squares."""
