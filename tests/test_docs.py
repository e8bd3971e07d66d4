"""The README and the docs site stay true: the README is short and its links land on pages of
the site, and the Python examples of the user guide run as written.

(`mkdocs build --strict` itself runs in CI: `.ci/run`.)
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _nav_pages() -> set[str]:
    text = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    nav = text[text.index("\nnav:"):]
    nav = nav[:re.search(r"\n\S", nav[1:]).start() + 1]
    return set(re.findall(r"([\w/.-]+\.md)", nav))


def _python_blocks(page: str) -> list[str]:
    text = (DOCS / page).read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, re.S)


def _run(code: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    (cwd / "example.py").write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, "example.py"], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, code + proc.stderr
    return proc


def _cli(*args: str, cwd: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "dcji_pin", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr


def test_readme_is_short_and_links_into_the_site():
    assert len(README.splitlines()) <= 250
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert "docs/index.md" in local and "docs/model-files.md" in local
    nav = _nav_pages()
    for link in local:
        assert (ROOT / link).is_file(), link
        if link.startswith("docs/"):
            assert link.removeprefix("docs/") in nav, f"{link} is not in mkdocs.yml's nav"


def test_every_page_is_in_the_nav():
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert pages == _nav_pages()


def test_getting_started_examples_run(tmp_path):
    loading, api, figures = _python_blocks("getting-started.md")
    _cli("plan", "trident_snake_body", "--quiet", "--no-plots", cwd=tmp_path)
    _run(loading, tmp_path)
    (tmp_path / "out").mkdir()
    _run(api, tmp_path)
    assert (tmp_path / "out" / "plan" / "results.json").is_file()
    assert (tmp_path / "out" / "xy.svg").is_file()
    assert (tmp_path / "out" / "view.html").stat().st_size > 10_000
    _run(figures, tmp_path)
    for stem in ("xy", "error", "controls", "coordinates"):
        assert (tmp_path / "fig" / f"{stem}.png").is_file(), stem


# What the examples' comments claim, checked after each example has run.
CLAIMS = {
    "model-files.md": "assert (system.nq, system.nv, system.l, system.m, system.r)"
                      " == (7, 5, 3, 2, 3)\n"
                      "assert np.abs(system.A(q) @ system.G(q)).max() < 1e-12\n",
    "paper.md": "assert np.abs(ts.M_corrected(q)"
                " - ts.paper_M_from_robot(system.robot, q)).max() < 1e-12\n"
                "assert np.abs(ts.G43(q) - ts.paper_G_from_system(system, q)).max() < 1e-12\n",
}


@pytest.mark.parametrize("page", sorted(CLAIMS))
def test_reference_examples_run_and_hold(page, tmp_path):
    (code,) = _python_blocks(page)
    _run(code + "\n" + CLAIMS[page], tmp_path)
