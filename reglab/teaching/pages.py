"""A lab's reference tables, generated from its code: for ``reglab list`` and the lab pages.

A lab's page (:attr:`reglab.Lab.page`; reglab's own are ``docs/labs/<lab>.md``) is written by hand,
except the block between the markers ``<!-- reglab:tables:begin -->`` and ``<!-- reglab:tables:end -->``:
ports, parameters, parameter sets, scenarios with their spec, operating points.  That block is what
:func:`lab_tables` returns for the lab, so it cannot drift from the code: ``tests/test_lab_pages.py`` compares them, and

    python -m reglab.teaching.pages [LAB ...]

rewrites the block of every registered lab's page (or of the labs named: a name or FILE.py:CLASS)
after a change.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

from reglab.errors import ReglabError
from reglab.model.lab import Lab

__all__ = ["BEGIN", "END", "describe", "lab_tables", "update_page"]

BEGIN = "<!-- reglab:tables:begin (generated from the code by `python -m reglab.teaching.pages`; do not edit) -->"
END = "<!-- reglab:tables:end -->"
_BLOCK = re.compile(re.escape(BEGIN.split(" (")[0]) + r".*?" + re.escape(END), re.S)


def describe(lab: Lab[Any]) -> dict[str, Any]:
    """Everything ``reglab list LAB`` shows, as plain data."""
    from reglab.model.parameters import GROUPS

    declared = lab.parameter_type.declaration()
    return {
        "name": lab.name,
        "title": lab.title,
        "scenarios": {s.name: s.description for s in lab.scenarios.values()},
        "default_scenario": lab.default_scenario,
        "parameter_sets": {name: dict(values) for name, values in lab.parameter_sets.items()},
        "default_parameter_set": lab.default_parameter_set,
        "operating_points": {name: point.description for name, point in lab.operating_points.items()},
        "ports": {
            "inputs": [p.to_dict() for p in lab.inputs],
            "outputs": [p.to_dict() for p in lab.outputs],
            "references": [p.to_dict() for p in lab.references],
            "states": [p.to_dict() for p in lab.states],
        },
        "parameters": {
            group: [info.to_dict() for info in declared.values() if info.group == group] for group in GROUPS
        },
        "metrics": [{"name": m.name, "unit": m.unit, "description": m.description} for m in lab.metric_definitions()],
    }


def _cell(text: Any) -> str:
    # A pipe would end the cell; Markdown tables have no other escape worth the name.
    return str(text).replace("|", "\\|")


def _table(header: tuple[str, ...], rows: list[tuple[Any, ...]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def _value(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def lab_tables(lab: Lab[Any]) -> str:
    """The generated block of a lab's page, markers included."""
    e = describe(lab)
    out = [BEGIN, "", "### Ports", ""]
    for kind in ("inputs", "outputs", "references", "states"):
        ports = e["ports"][kind]
        out.append(f"**{kind.capitalize()}**" + ("" if ports else ": none"))
        out.append("")
        if not ports:
            continue
        rows: list[tuple[Any, ...]] = []
        for port in ports:
            what = port["description"]
            if kind == "inputs":
                absolute = port["variable"] == "absolute"
                what += " (absolute)" if absolute else f" (deviation from {port['operating_value']:g})"
            if kind == "outputs" and port["noise_width"]:
                what += f"; noise uniform, width {port['noise_width']:g} {port['unit']}".rstrip()
            rows.append((f"`{port['name']}`", port["unit"] or "-", port["range"], what))
        out += [*_table(("name", "unit", "range", "what"), rows), ""]
    out += ["### Parameters", "", "Set one with `--set NAME=VALUE`.", ""]
    for group, infos in e["parameters"].items():
        if infos:
            params = [(f"`{i['name']}`", _value(i["default"]), i["accepted"], i["description"]) for i in infos]
            out += [f"**{group}**", "", *_table(("name", "default", "accepted", "what"), params), ""]
    out += ["### Parameter sets", "", "Choose one with `--params NAME`.", ""]
    sets: list[tuple[Any, ...]] = []
    for name, values in e["parameter_sets"].items():
        changes = ", ".join(f"{k} = {_value(v)}" for k, v in values.items()) or "the defaults"
        sets.append((f"`{name}`" + (" (default)" if name == e["default_parameter_set"] else ""), changes))
    out += [*_table(("set", "differs from the defaults in"), sets), ""]
    out += ["### Scenarios and their spec", "", "Choose one with `--scenario NAME`.", ""]
    metrics = {m["name"]: m for m in e["metrics"]}
    for scenario in lab.scenarios.values():
        default = " (default)" if scenario.name == e["default_scenario"] else ""
        out += [f"**`{scenario.name}`**{default}: {scenario.description}", ""]
        requirements = scenario.spec.requirements
        if not requirements:
            out += ["No spec: an open-loop comparison that reports, rather than grades.", ""]
            continue
        spec: list[tuple[Any, ...]] = []
        for req in requirements:
            metric = metrics.get(req.metric, {"unit": "", "description": ""})
            bound = f"{req.sense} {req.bound:g} {metric['unit']}".rstrip()
            spec.append((f"`{req.metric}`", bound, metric["description"]))
        out += [*_table(("metric", "bound", "what it measures"), spec), ""]
    out += ["### What `reglab check` varies", ""]
    variations = lab.variations
    units = {p.name: p.unit for p in lab.states}
    bands: list[tuple[Any, ...]] = [
        (f"`{name}`", f"±{100 * width:g} % of the nominal value") for name, width in variations.parameters.items()
    ]
    bands += [
        (f"`{name}` (initial)", f"±{width:g} {units.get(name, '')} around the scenario's start".replace("  ", " "))
        for name, width in variations.initial_state.items()
    ]
    if bands:
        out += [
            "Each variation draws the true plant within these bands (the controller is told only the nominal "
            "values), a start within these bands, and a fresh noise seed.",
            "",
            *_table(("quantity", "band"), bands),
            "",
        ]
    else:
        out += ["Only the noise seed: the lab declares no bands.", ""]
    if variations.why:
        out += [variations.why, ""]
    out += ["### Operating points", "", "Linearize at one with `reglab linearize LAB --at NAME`.", ""]
    points = [(f"`{name}`", description) for name, description in e["operating_points"].items()]
    out += [*_table(("name", "what"), points), "", END]
    return "\n".join(out)


def update_page(path: str | Path, lab: Lab[Any]) -> bool:
    """Rewrite the generated block of the page at ``path``; True when it changed."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if not _BLOCK.search(text):
        raise ReglabError(f"{path} has no block between {BEGIN.split(' (')[0]} and {END}; add the two markers")
    new = _BLOCK.sub(lambda _: lab_tables(lab), text, count=1)
    if new != text:
        path.write_text(new, encoding="utf-8")
    return new != text


def main(argv: list[str]) -> int:
    """Rewrite the tables of every registered lab's page (``Lab.page``), or of the labs named."""
    from reglab.model.registry import lab_class, lab_names, load_lab

    for name in argv or lab_names():
        cls = lab_class(name)
        page = cls.page_path()
        if cls.page is None:
            print(f"lab {cls.name}: declares no page (Lab.page)")
        elif page is None:
            print(f"lab {cls.name}: its page {cls.page} is missing (write it with the two markers, then run again)")
        else:
            changed = update_page(page, load_lab(cls))
            print(f"{page}: {'updated' if changed else 'up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
