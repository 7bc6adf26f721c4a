"""The published JSON documents: one declaration, a generated reference, a reader that refuses a missing key."""

import json
from pathlib import Path

import pytest

from feedmix.outputs import DOCUMENTS, check, reference
from feedmix.pipeline.catalog import CATALOG, CatalogError

ROOT = Path(__file__).resolve().parents[1]


def test_docs_outputs_md_is_the_generated_reference():
    assert (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8") == reference(), \
        "regenerate it: python -m feedmix.outputs > docs/outputs.md"


def test_every_json_entry_of_the_catalog_is_declared():
    json_entries = {e.name for e in CATALOG.values() if e.kind in ("json", "keyed_json") and e.name != "ingest_reports"}
    assert json_entries == {e.name for e in CATALOG.values() if e.schema}
    assert {e.schema for e in CATALOG.values() if e.schema} == set(DOCUMENTS)


def test_a_document_without_an_always_written_key_is_refused_in_one_line(tmp_path):
    doc = {"n": 3, "n_failed": 0}
    (tmp_path / "gain_summary.json").write_text(json.dumps(doc))
    with pytest.raises(CatalogError, match=r"gain_summary.json: missing key 'claim' \(and \d+ more\); it was not "
                                           r"written by this feedmix version"):
        CATALOG["gain_summary"].load(tmp_path)


def test_check_names_undeclared_and_missing_keys():
    assert check("contact_summary", {"laws": {}, "bogus": 1})[-1] == \
        "contact_summary: key 'bogus' is not declared in feedmix.outputs"
    # a key of a mapping whose keys are data is declared by its pattern, a dot inside a key is one part
    problems = check("wear_summary", {"comparison": {"k_a_for_claim": {"0.16": 1e-3}}})
    assert not any("k_a_for_claim" in p for p in problems)
    assert "wear_summary: missing key 'comparison.gain'" in problems


def test_every_document_is_stamped_with_version_and_a_schema_reference_that_exists():
    from pathlib import Path

    from feedmix import __version__
    from feedmix.outputs import DOCUMENTS, check, stamp

    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    for name in DOCUMENTS:
        doc = stamp(name, {})
        assert doc["feedmix_version"] == __version__
        file, anchor = doc["schema"].split("#")
        assert file == "docs/outputs.md" and f'<a id="{anchor}"></a>' in text, name
        assert not [p for p in check(name, doc) if "not declared" in p], name
    assert stamp("fusion", {"feedmix_version": "0.0.9"})["feedmix_version"] == "0.0.9"  # a document's own kept
