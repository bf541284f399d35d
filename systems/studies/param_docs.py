"""Markdown tables of the declared parameters (docs/parameters.md is generated from them).

    print(scenario_tables())        # one table per parameter set used by a scenario

The FMU variable tables are added by tools/doc_tables.py, which writes the page.
"""
from __future__ import annotations

from systems.params.declare import declared
from systems.studies.scenarios import SCENARIOS


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def parameter_table(cls) -> str:
    rows = ["| name | default | unit | bounds | description |", "| --- | --- | --- | --- | --- |"]
    for d in declared(cls):
        rows.append(f"| `{d.name}` | {_cell(d.default_text())} | {d.unit} | {_cell(d.bounds) or '-'} | "
                    f"{_cell(d.doc)} |")
    return "\n".join(rows)


def scenario_tables() -> str:
    """A section per parameter set, naming the scenarios that use it."""
    users: dict = {}
    for sc in SCENARIOS.values():
        users.setdefault(sc.params, []).append(sc.name)
    parts = []
    for cls, names in users.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        parts.append(f"### `{cls.__name__}`: {', '.join(f'`{n}`' for n in names)}\n\n{doc}\n\n"
                     f"{parameter_table(cls)}")
    return "\n\n".join(parts)
