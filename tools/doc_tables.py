"""The generated part of docs/parameters.md: scenario parameters and FMU variables.

    python tools/doc_tables.py            # check: exit 1 and a diff when the page is stale
    python tools/doc_tables.py --write    # regenerate the page's generated block (make doc-tables)

Both tables come from the parameter declarations (systems.params.declare) through the
same code that builds the FMUs (fmu_build.runtime.models, builtin), so they cannot drift apart.
A development tool of the checkout (it writes docs/): it is not part of the installed package.
"""
from __future__ import annotations

import difflib
import sys
from pathlib import Path

from systems.studies.param_docs import scenario_tables

from fmu_build.cgen.probing import analyse
from fmu_build.runtime import builtin

BEGIN = "<!-- BEGIN GENERATED: parameters -->"
END = "<!-- END GENERATED: parameters -->"
PAGE = Path(__file__).resolve().parent.parent / "docs" / "parameters.md"


def _start(v) -> str:
    if v.start is None:
        return "-"
    return v.start if isinstance(v.start, str) else f"{v.start:g}"


def fmu_table(name: str) -> str:
    """The variables of a model's FMU; column C FMU: what a C FMU built with the defaults fixes
    (``fmu_build.cgen.probing.analyse``: 'fixed', or '> 0' where only 0 changes the structure)."""
    spec = builtin.get_spec(name)
    st = analyse(spec)
    rows = [f"### `{name}` ({spec.role})", "", spec.description, "",
            "| variable | causality | start | unit | C FMU | description |", "| --- | --- | --- | --- | --- | --- |"]
    for v in spec.variables:
        c = "fixed" if v.key in st.fixed and v.causality == "parameter" else "> 0" if v.key in st.positive else ""
        rows.append(f"| `{v.name}` | {v.causality} | {_start(v)} | {v.unit or '-'} | {c} | "
                    f"{v.description.replace('|', '/')} |")
    return "\n".join(rows)


def render() -> str:
    """The text between the markers."""
    return "\n\n".join([
        "## Scenario parameters (`ptes simulate SCENARIO --set NAME=VALUE`)",
        scenario_tables(),
        "## FMU variables (`ptes fmu build`; the `_n2` models as built with `--dim 2`)",
        "Column *C FMU*: the parameters a C FMU built with the defaults fixes (another value changes "
        "the diagram's blocks; `ptes fmu build --target c --set NAME=VALUE` builds one for it) and "
        "those that must stay > 0; the pythonfmu FMUs take any value (docs/fmu.md section 10).",
        *[fmu_table(n) for n in builtin.model_names(2)],
    ])


def splice(page: str) -> str:
    """The page with its generated block replaced by ``render()``."""
    if BEGIN not in page or END not in page:
        raise ValueError(f"{PAGE} lacks the markers {BEGIN} / {END}")
    head, rest = page.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{render()}\n{END}{tail}"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    old = PAGE.read_text()
    new = splice(old)
    if "--write" in argv:
        PAGE.write_text(new)
        return 0
    if new != old:
        sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                   str(PAGE), "generated"))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
