"""The scenario documentation lists every field of the schema as it is now."""

from pathlib import Path

from ridetherm.scenario import schema_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenario-format.md"


def test_doc_has_the_generated_field_tables():
    assert schema_markdown() in DOC.read_text(encoding="utf-8"), (
        "docs/scenario-format.md is stale: regenerate its Fields section from schema_markdown()"
    )


def test_doc_example_is_the_shipped_example():
    ex = (DOC.parent.parent / "scenarios" / "explicit-road.toml").read_text(encoding="utf-8")
    assert ex in DOC.read_text(encoding="utf-8")
