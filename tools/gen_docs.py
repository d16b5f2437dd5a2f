#!/usr/bin/env python3
"""Regenerate every parameter table in the Markdown docs from its ParamSpec (the single source of truth).

A table is marked in a ``.md`` file as::

    <!-- spec: nmni_fusion.params:MadgwickParams -->
    ...generated table...
    <!-- /spec -->

``python tools/gen_docs.py`` rewrites the tables in place; ``--check`` exits 1 when any is stale
(the workspace test ``test/test_docs_in_sync.py`` runs the check).
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- spec: (?P<ref>[\w.]+:\w+) -->\n)(?P<body>.*?)(<!-- /spec -->)", re.S)


def render(ref: str) -> str:
    mod, cls = ref.split(":")
    return getattr(importlib.import_module(mod), cls).markdown_table()


def process(text: str) -> str:
    return BLOCK.sub(lambda m: m.group(1) + render(m.group("ref")) + m.group(4), text)


def doc_files() -> list[Path]:
    skip = {".venv", "build", "install", "log", ".git"}
    return [p for p in ROOT.rglob("*.md") if not (set(p.relative_to(ROOT).parts) & skip)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report stale tables")
    a = ap.parse_args(argv)
    stale = []
    for f in doc_files():
        old = f.read_text()
        try:
            new = process(old)
        except (ImportError, AttributeError, ValueError) as e:
            print(f"gen_docs: error: {f.relative_to(ROOT)}: {e}", file=sys.stderr)
            return 2
        if new != old:
            stale.append(f)
            if not a.check:
                f.write_text(new)
    for f in stale:
        print(f"{'stale' if a.check else 'updated'}: {f.relative_to(ROOT)}")
    return 1 if (a.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
