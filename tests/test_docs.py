"""The documentation site (``make docs``): mkdocs builds it strictly (a broken link, nav
entry or docstring reference fails), and the API pages carry the docstrings' text."""

from __future__ import annotations

import html
import inspect
import itertools
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fsi.geometry.kinematics import rotation

ROOT = Path(__file__).parents[1]


def text(page: Path) -> str:
    """A built page's visible text, whitespace collapsed."""
    return re.sub(r"\s+", " ", html.unescape(re.sub(r"<[^>]+>", " ", page.read_text())))


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    # not --quiet: it hides the warnings that --strict counts
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    return out


def test_every_subpackage_has_an_api_page():
    nav = (ROOT / "mkdocs.yml").read_text()
    for init in sorted((ROOT / "fsi").glob("*/__init__.py")):
        page = ROOT / "docs" / "api" / f"{init.parent.name}.md"
        assert page.is_file(), f"no API page for fsi.{init.parent.name}"
        assert f"api/{page.name}" in nav, f"{page.name} is not in mkdocs.yml's nav"
        assert f"::: fsi.{init.parent.name}" in page.read_text()


def test_every_page_is_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in sorted((ROOT / "docs").rglob("*.md")):
        name = page.relative_to(ROOT / "docs").as_posix()
        assert f": {name}\n" in nav, f"docs/{name} is not in mkdocs.yml's nav"


def test_the_pages_are_built(site: Path):
    for page in ["index.html", "architecture/index.html", "case-format/index.html",
                 "api/index.html", "api/geometry/index.html", "api/simulation/index.html"]:
        assert (site / page).is_file(), page


def first_words(obj: object) -> str:
    """The start of an object's docstring up to its first markup, as the page shows it."""
    doc = inspect.getdoc(obj)
    assert doc, obj
    words = doc.split()[:6]
    plain = list(itertools.takewhile(lambda w: not set(w) & set("`*<>[]"), words))
    assert len(plain) >= 3, doc
    return " ".join(plain)


def test_the_api_pages_carry_the_docstrings(site: Path):
    from fsi.simulation.simulation import Simulation

    for page, name, obj in [
        ("api/simulation/index.html", "fsi.simulation.simulation.Simulation", Simulation),
        ("api/geometry/index.html", "fsi.geometry.kinematics.rotation", rotation),
    ]:
        assert f'id="{name}"' in (site / page).read_text(), f"{name} not on {page}"
        assert first_words(obj) in text(site / page), f"{name}'s docstring not on {page}"
    face = text(site / "api/index.html")
    assert "fsi.read_timeseries" in face and "rigid and flexible particles" in face
