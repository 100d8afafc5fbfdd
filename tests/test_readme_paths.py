"""The README's paths exist in a checkout: every linked or quoted results/, docs/ or benchmarks/
file, and every run folder it tells a user to pass to --run has its weights."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_every_checkpoint_the_readme_names_has_its_weights():
    runs = set(re.findall(r"--run (results/[\w./-]+)", README))
    assert runs, "the README names a committed run to export"
    for run in runs:
        assert (ROOT / run / "best" / "model.safetensors").is_file(), f"{run}: no best/model.safetensors in the checkout"
        assert (ROOT / run / "best" / "config.json").is_file(), f"{run}: no best/config.json"


def test_every_linked_file_exists():
    links = set(re.findall(r"\]\(((?:results|docs|benchmarks)/[^)#\s]+)\)", README))
    assert len(links) > 10
    missing = sorted(link for link in links if not (ROOT / link).exists())
    assert not missing, f"README links to files that are not in the checkout: {missing}"


def test_every_file_the_results_page_links_exists():
    page = ROOT / "docs" / "results.md"
    links = set(re.findall(r"\]\(([^)#\s:]+)\)", page.read_text()))
    assert len(links) > 10
    missing = sorted(link for link in links if not (page.parent / link).exists())
    assert not missing, f"docs/results.md links to files that are not in the checkout: {missing}"
