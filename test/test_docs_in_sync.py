"""The docs are generated where they hold figures or parameters, and must not drift: parameter tables from the
ParamSpec dataclasses, result figures and tables from the JSON files the benchmarks write (tools/gen_docs.py)."""

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _gen():
    spec = importlib.util.spec_from_file_location("gen_docs", ROOT / "tools" / "gen_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_generated_part_matches_its_source():
    gen = _gen()
    files = gen.doc_files()
    refs = [m.group("ref") for f in files for m in gen.BLOCK.finditer(f.read_text())]
    assert refs, "no generated parameter tables found in the docs"
    for f in files:
        text = f.read_text()
        assert gen.process(text) == text, f"{f.relative_to(ROOT)} is stale: run python tools/gen_docs.py"


def test_a_figure_that_disagrees_with_its_results_file_is_found(tmp_path):
    gen = _gen()
    doc = (
        'x <!-- result: benchmarks/results/broad.json results.vqf/6d.07_undisturbed_fast_rotation_B.'
        'total_rmse_deg .3f -->9.999<!-- /result --> y'
    )
    if not (ROOT / "benchmarks/results/broad.json").exists():
        import pytest

        pytest.skip("benchmarks/results/broad.json not written yet")
    out = gen.process(doc)
    assert out != doc and "9.999" not in out
    assert gen.process(out) == out


def test_node_reference_documents_every_node_spec():
    gen = _gen()
    text = (ROOT / "docs" / "nodes.md").read_text()
    refs = set(m.group("ref") for m in gen.BLOCK.finditer(text))
    for pkg in ("imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference"):
        assert any(r.startswith(pkg + ".") for r in refs), f"docs/nodes.md has no parameter table from {pkg}"


def test_readme_is_short_and_has_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    assert re.search(r"scripts/test\.sh", text) and re.search(r"scripts/bench\.sh", text)
    for link in re.findall(r"\]\(((?:docs|imu_driver|nmni_fusion|oacp_inclinometer|redundancy_monitor)/[^)#]+)", text):
        assert (ROOT / link).exists(), f"README links to a missing file: {link}"


def test_docs_describe_the_software_not_its_history():
    gen = _gen()
    bad = []
    for f in gen.doc_files():
        for i, line in enumerate(f.read_text().splitlines(), 1):
            if re.search(r"\bissues? #?\d+\b", line, re.I):
                bad.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not bad, "issue numbers in the docs:\n" + "\n".join(bad)


def test_doc_links_resolve():
    gen = _gen()
    bad = []
    for f in gen.doc_files():
        for target in re.findall(r"\]\(([^)\s]+)\)", f.read_text()):
            if re.match(r"^[a-z]+:", target) or target.startswith("#"):
                continue
            path = target.split("#")[0]
            if path and not (f.parent / path).exists():
                bad.append(f"{f.relative_to(ROOT)} -> {target}")
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_every_results_file_is_read_by_a_document_a_test_or_a_tool():
    """A results file nothing reads is a snapshot that no check keeps current: it would go stale unnoticed."""
    readers = [
        p
        for p in ROOT.rglob("*")
        if p.suffix in (".md", ".py")
        and p.is_file()
        and ".venv" not in p.parts
        and ".git" not in p.parts
        and "results" not in p.relative_to(ROOT).parts[:2]
    ]
    text = "\n".join(p.read_text(errors="replace") for p in readers)
    orphans = [
        f.name for f in sorted((ROOT / "benchmarks" / "results").iterdir()) if f.is_file() and f.name not in text
    ]
    assert not orphans, f"results files that no document, test or tool reads: {orphans}"
