"""roachevo: evolve the leg tips of a small hexapod robot in simulation."""

__version__ = "0.1.0"
