"""No dead references: every relative link in the Markdown docs, every file and every
dotted path that a zoo config names exists."""

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
CONFIGS = sorted((ROOT / "zoo_configs").glob("*.yml"))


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
