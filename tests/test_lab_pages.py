"""The lab pages (docs/labs/<lab>.md): one per lab, their tables generated from the code, their links alive."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from reglab.model.registry import lab_names, load_lab
from reglab.teaching.pages import BEGIN, END, lab_tables, update_page

ROOT = Path(__file__).resolve().parents[1]
PAGES = ROOT / "docs" / "labs"


@pytest.mark.parametrize("name", lab_names())
def test_each_lab_has_a_page_whose_tables_are_the_codes(name):
    page = PAGES / f"{name}.md"
    assert page.is_file(), f"no page docs/labs/{name}.md"
    text = page.read_text(encoding="utf-8")
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    block = text[text.index(BEGIN) : text.index(END) + len(END)]
    assert block == lab_tables(load_lab(name)), (
        f"docs/labs/{name}.md is stale: run python -m reglab.teaching.pages docs/labs"
    )


@pytest.mark.parametrize("name", lab_names())
def test_a_page_explains_before_it_tabulates(name):
    text = (PAGES / f"{name}.md").read_text(encoding="utf-8")
    prose = text[: text.index(BEGIN)]
    assert prose.startswith("# ")
    for heading in ("## The plant", "## Scenarios and spec", "## The thesis and reglab"):
        assert heading in prose, f"docs/labs/{name}.md lacks {heading!r}"
    # Equations in Markdown math, which renders on a code forge.
    assert "$$" in prose or "```mermaid" in prose


def test_every_link_and_image_in_the_docs_exists():
    pages = [*PAGES.glob("*.md"), ROOT / "README.md"]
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
