"""fsi: rigid and flexible particles carried by two-dimensional Stokes flow."""

__version__ = "0.1.0"
