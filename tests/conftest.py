"""Shared fixtures. Import mpi4py.MPI before dolfinx everywhere."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from mpi4py import MPI  # noqa: E402,F401
