"""FreeMesh: self-learning all-quad mesh generation by element extraction (FreeMesh-S)."""

__version__ = "0.1.0"
