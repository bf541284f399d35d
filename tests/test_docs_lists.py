"""The lists in the docs are complete: every scenario and every command in docs/cli.md, every
system package (system-packages.txt) in the README's table, with its reason, every extra of
pyproject.toml in the installation tables; the README stays short."""
from __future__ import annotations

import re
from pathlib import Path

from ptes import cli
from systems.studies.scenarios import SCENARIOS

ROOT = Path(__file__).resolve().parent.parent


def _commands(parser, prefix="ptes") -> list[str]:
    """'ptes simulate', 'ptes fmu build', ... for every (sub)command of the parser."""
    out = []
    for action in parser._actions:
        if action.__class__.__name__ == "_SubParsersAction":
            for name, sub in action.choices.items():
                inner = _commands(sub, f"{prefix} {name}")
                out += inner or [f"{prefix} {name}"]
    return out


def test_cli_page_covers_every_scenario_and_command():
    page = (ROOT / "docs" / "cli.md").read_text()
    missing = [name for name in SCENARIOS if f"`{name}`" not in page]
    assert not missing, f"docs/cli.md does not describe the scenarios {missing}"
    commands = _commands(cli.build_parser())
    assert "ptes fmu verify" in commands and "ptes scenarios" in commands
    missing = [c for c in commands if not re.search(rf"^\s*{re.escape(c)}\b", page, re.M)]
    assert not missing, f"docs/cli.md's synopsis lacks {missing}"
    sections = re.findall(r"^## .*$", page, re.M)
    for c in commands:
        assert any(f"`{c}" in s for s in sections), f"docs/cli.md has no section on {c}"


def test_readme_tables_the_system_packages():
    listed = []
    for line in (ROOT / "system-packages.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            pkg, _check, need, why = line.split(maxsplit=3)
            listed.append(f"| {pkg} | {'demo, test' if need == 'demo' else 'test'} | {why} |")
    lines = (ROOT / "README.md").read_text().splitlines()
    start = lines.index("| Debian package | for | why |") + 2          # after the header and the rule
    end = next(k for k in range(start, len(lines)) if not lines[k].startswith("|"))
    assert [row.replace("`", "") for row in lines[start:end]] == listed


def _extras() -> list[str]:
    text = (ROOT / "pyproject.toml").read_text()
    block = text.split("[project.optional-dependencies]", 1)[1].split("\n[", 1)[0]
    return re.findall(r"^(\w+) = \[", block, re.M)


def test_the_installation_tables_name_every_extra():
    extras = _extras()
    assert {"numba", "cross", "dask", "test"} <= set(extras)
    readme = (ROOT / "README.md").read_text()
    install = (ROOT / "docs" / "install.md").read_text()
    for extra in extras:
        assert f"| `{extra}` |" in install, f"docs/install.md's extras table lacks {extra}"
        if extra != "test":                                   # the checkout's, not a user's
            assert f"| `{extra}` |" in readme, f"the README's extras table lacks {extra}"


def test_the_readme_stays_under_12_kb():
    size = len((ROOT / "README.md").read_bytes())
    assert size < 12_000, f"README.md is {size} bytes: move detail into docs/"
