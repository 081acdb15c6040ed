"""A study's results directory as written by :mod:`fsi.app.study`: what marks one and
its summary table."""

from __future__ import annotations

import csv
from pathlib import Path


def read_summary(path: str | Path) -> list[dict[str, str]]:
    """summary.csv as rows of strings."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def is_study(path: str | Path) -> bool:
    """A study's results directory (summary.csv and cases/)."""
    p = Path(path)
    return (p / "summary.csv").is_file() and (p / "cases").is_dir()
