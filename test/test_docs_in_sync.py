"""Parameter tables in the docs are generated from the ParamSpec dataclasses and must not drift."""
import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _gen():
    spec = importlib.util.spec_from_file_location("gen_docs", ROOT / "tools" / "gen_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_spec_table_matches_its_dataclass():
    gen = _gen()
    files = gen.doc_files()
    refs = [m.group("ref") for f in files for m in gen.BLOCK.finditer(f.read_text())]
    assert refs, "no generated parameter tables found in the docs"
    for f in files:
        text = f.read_text()
        assert gen.process(text) == text, f"{f.relative_to(ROOT)} is stale: run python tools/gen_docs.py"


def test_readme_documents_every_node_spec():
    gen = _gen()
    text = (ROOT / "README.md").read_text()
    refs = set(m.group("ref") for m in gen.BLOCK.finditer(text))
    # each node package contributes at least one table to the top-level README
    for pkg in ("imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference"):
        assert any(r.startswith(pkg + ".") for r in refs), f"README has no parameter table from {pkg}"
    assert re.search(r"scripts/test\.sh", text) and re.search(r"scripts/bench\.sh", text)
