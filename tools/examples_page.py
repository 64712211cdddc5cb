"""Print docs/examples.md: every example with the comment block at its top.

    python tools/examples_page.py > docs/examples.md

``tests/unit/test_docs_site.py`` checks that the page is current.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def header(path: Path) -> str:
    """The example's own description: the TOML comment block at the top, or
    the Python module docstring."""
    text = path.read_text()
    if path.suffix == ".py":
        return ast.get_docstring(ast.parse(text)) or ""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].removeprefix(" "))
    return "\n".join(lines)


def page() -> str:
    out = [
        "# Examples",
        "",
        "Every file in `examples/` of the repository, with the description at "
        "its top. Experiment files run with `vrheo run FILE` (sweeps with "
        "`vrheo sweep FILE`); Python scripts with `python FILE`.",
        "",
    ]
    files = sorted(EXAMPLES.glob("*.toml")) + sorted(EXAMPLES.glob("*.py"))
    for f in files:
        out += [f"## `{f.name}`", "", "```text", header(f).rstrip(), "```", ""]
    return "\n".join(out)


if __name__ == "__main__":
    sys.stdout.write(page())
