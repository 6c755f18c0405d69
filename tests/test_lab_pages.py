"""The lab pages (docs/labs/<lab>.md): one per lab, their tables generated from the code, their links alive."""

from __future__ import annotations

import re
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from reglab.model.registry import ENTRY_POINT_GROUP, lab_class, lab_names, load_lab
from reglab.teaching.pages import BEGIN, END, lab_tables, update_page

ROOT = Path(__file__).resolve().parents[1]
PAGES = ROOT / "docs" / "labs"


def pages() -> list[tuple[str, Path]]:
    """Each registered lab that declares a page (``Lab.page``), with the page."""
    out = []
    for name in lab_names():
        cls = lab_class(name)
        if cls.page is not None:
            path = cls.page_path()
            assert path is not None, f"lab {name} declares page {cls.page!r}, which is not beside its module"
            out.append((name, path))
    return out


def test_each_of_reglabs_own_labs_has_a_page_in_docs_labs():
    own = [point.name for point in entry_points(group=ENTRY_POINT_GROUP) if point.value.startswith("reglab.labs.")]
    assert len(own) == 8
    assert {name: path for name, path in pages() if name in own} == {name: PAGES / f"{name}.md" for name in own}


@pytest.mark.parametrize(("name", "page"), pages())
def test_each_lab_page_s_tables_are_the_codes(name, page):
    text = page.read_text(encoding="utf-8")
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    block = text[text.index(BEGIN) : text.index(END) + len(END)]
    assert block == lab_tables(load_lab(name)), f"{page} is stale: run python -m reglab.teaching.pages"


@pytest.mark.parametrize(("name", "page"), pages())
def test_a_page_explains_before_it_tabulates(name, page):
    text = page.read_text(encoding="utf-8")
    prose = text[: text.index(BEGIN)]
    assert prose.startswith("# ")
    for heading in lab_class(name).page_sections:
        assert heading in prose, f"{page.name} lacks {heading!r}"
    # Equations in Markdown math, which renders on a code forge.
    assert "$$" in prose or "```mermaid" in prose


@pytest.mark.parametrize("page", sorted(PAGES.glob("*.md")), ids=lambda p: p.name)
def test_every_python_block_on_a_lab_page_runs(page, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for k, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.S)):
        exec(compile(block, f"{page.name}, block {k + 1}", "exec"), {"__name__": "__main__"})


def test_every_link_and_image_in_the_docs_exists():
    pages = [*PAGES.glob("*.md"), *(ROOT / "docs").glob("*.md"), ROOT / "README.md", ROOT / "CHANGELOG.md"]
    for page in pages:
        text = page.read_text(encoding="utf-8")
        assert "/work/" not in text, f"{page.name} names a path on the machine it was written on"
        # A relative path a page names is a file of the repository (a clone has nothing beside it).
        for relative in re.findall(r"(?:\.\./)+[\w.\-/]*", text):
            target = (page.parent / relative).resolve()
            assert target.is_relative_to(ROOT) and target.exists(), f"{page.name} points outside: {relative}"
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if re.match(r"[a-z]+://", target):
                continue
            assert (page.parent / target).resolve().exists(), f"{page.relative_to(ROOT)} links to missing {target}"


def test_update_page_rewrites_a_stale_block_and_refuses_a_page_without_markers(tmp_path):
    lab = load_lab("pendulum")
    page = tmp_path / "pendulum.md"
    page.write_text(f"# Pendulum\n\nprose\n\n{BEGIN}\nold\n{END}\n\nmore prose\n", encoding="utf-8")
    assert update_page(page, lab) is True
    text = page.read_text(encoding="utf-8")
    assert lab_tables(lab) in text and text.startswith("# Pendulum\n\nprose") and text.endswith("more prose\n")
    assert update_page(page, lab) is False
    bare = tmp_path / "bare.md"
    bare.write_text("# no markers\n", encoding="utf-8")
    from reglab.errors import ReglabError

    with pytest.raises(ReglabError, match="add the two markers"):
        update_page(bare, lab)
