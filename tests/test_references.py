"""No dead references: every relative link in the Markdown docs (and its heading anchor),
every file and every dotted path that a zoo config names exists; and the user documents
and docstrings speak of the software, not of how it was built (no planning documents,
tickets, work rounds or sessions, no developer's paths)."""

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
CONFIGS = sorted((ROOT / "zoo_configs").glob("*.yml"))
SOURCES = sorted((ROOT / "cadqn_sb3").rglob("*.py"))

#: Words of the building process, not of the software.
HISTORY = [
    re.compile(r"\bSPEC\b"),
    re.compile(r"\bissues? #?\d+|\bthe issue\b", re.I),
    re.compile(r"\b(?:this|last|previous|next|earlier|later) (?:round|session)s?\b", re.I),
    re.compile(r"\b(?:round|session)[- ]\d", re.I),
    re.compile(r"/work/|/home/\w+|/Users/\w+"),
]


def slug(heading: str) -> str:
    """A heading's anchor as myst-parser (``myst_heading_anchors``) and GitHub make it."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(doc: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
    return {slug(re.sub(r"[`*]", "", h)) for h in re.findall(r"^#{1,6} (.+)$", text, re.M)}


def history_in(text: str) -> list[str]:
    return [m.group(0) for pattern in HISTORY for m in pattern.finditer(text)]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_link_anchor_in_the_docs_names_a_heading(doc):
    links = re.findall(r"\]\(([^)#\s]*)#([^)\s]+)\)", doc.read_text())
    missing = [
        f"{page}#{anchor}"
        for page, anchor in links
        if not re.match(r"[a-z]+:", page) and anchor not in anchors(doc.parent / page if page else doc)
    ]
    assert not missing


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_the_docs_tell_no_development_history(doc):
    text = doc.read_text()
    if doc.name == "CHANGELOG.md":  # its headings may name releases and topics freely
        text = "\n".join(line for line in text.splitlines() if not line.startswith("#"))
    assert not history_in(text)


def test_the_docstrings_tell_no_development_history():
    found = []
    for path in SOURCES:
        source = path.read_text()
        texts = [
            ast.get_docstring(node, clean=False) or ""
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        ]
        texts += re.findall(r"^\s*#:(.*)$", source, re.M)  # Sphinx doc comments
        found += [f"{path.relative_to(ROOT)}: {word}" for text in texts for word in history_in(text)]
    assert not found


def test_the_history_check_catches_what_it_should():
    assert history_in("as SPEC section 9 asks, measured last round (issue 13); see /work/main")
    assert not history_in("ONNX session, rounds differently, search-then-fit rounds, round trip")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_relative_link_in_the_docs_exists(doc):
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", doc.read_text())
    local = [link for link in links if not re.match(r"[a-z]+:", link)]
    missing = [link for link in local if not (doc.parent / link).exists()]
    assert not missing


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_every_file_a_zoo_config_names_exists(config):
    named = re.findall(r"\b((?:zoo_configs|scripts|docs)/[\w./-]+\.\w+)", config.read_text())
    assert named and not [path for path in named if not (ROOT / path).exists()]


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_every_dotted_path_a_zoo_config_names_imports(config):
    paths = set(re.findall(r"\bcadqn_sb3(?:\.\w+)+", config.read_text()))
    assert paths
    for path in paths:
        module, _, name = path.rpartition(".")
        try:
            getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):  # a module path, e.g. python -m cadqn_sb3.training.zoo
            importlib.import_module(path)
