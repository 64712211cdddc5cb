"""The experiment-file key reference is generated from the schema."""

from pathlib import Path

from vrheo.cli.main import main
from vrheo.io.keys import keys_markdown, schema_keys

DOC = Path(__file__).resolve().parents[2] / "docs" / "keys.md"


def test_every_key_has_a_description_and_known_keys_are_listed():
    rows = schema_keys()
    keys = {r.key for r in rows}
    for k in ("fluid.eta", "geometry.l", "flow.N_u", "run.steps", "geometry.walls[]"):
        assert k in keys, k
    assert all(r.description for r in rows), [r.key for r in rows if not r.description]
    eta = next(r for r in rows if r.key == "fluid.eta")
    assert (eta.type, eta.default, eta.bounds) == ("number", "3.0", "> 0")


def test_docs_keys_page_is_the_generated_table():
    table = keys_markdown()
    text = DOC.read_text()
    assert text.rstrip().endswith(table), "regenerate: vrheo keys --markdown"


def test_keys_command(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    assert "fluid.eta" in out and "shear viscosity" in out
    assert main(["keys", "--markdown"]) == 0
    assert "| `fluid.eta` |" in capsys.readouterr().out
