"""fsi: rigid and flexible particles carried by two-dimensional Stokes flow."""

from importlib.metadata import version

__version__ = version("fsi")
