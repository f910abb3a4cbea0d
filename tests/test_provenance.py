"""The provenance footer (book/_ext/companion_provenance.py) reads the checkout truly."""

from __future__ import annotations

import hashlib
import importlib.util
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("companion_provenance", ROOT / "book/_ext/companion_provenance.py")
prov = importlib.util.module_from_spec(spec)
spec.loader.exec_module(prov)


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout.strip()


@pytest.fixture
def repo(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "environment.lock").write_text("numpy==2.0.0\n")
    git(tmp_path, "add", ".")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "lock")
    return tmp_path


def test_clean_then_dirty_tree(repo, monkeypatch):
    monkeypatch.setenv("COMPANION_PROFILE", "ci")
    p = prov.provenance(repo)
    assert p["commit"] == git(repo, "rev-parse", "HEAD") and p["dirty"] == "false"
    assert p["lock"] == hashlib.sha256(b"numpy==2.0.0\n").hexdigest()[:12]
    assert p["profile"] == "ci" and int(p["cpus"]) >= 1
    (repo / "environment.lock").write_text("numpy==2.1.0\n")
    p = prov.provenance(repo)
    assert p["dirty"] == "true" and p["changed"] == "1"
    assert p["lock"] == hashlib.sha256(b"numpy==2.1.0\n").hexdigest()[:12]
    html = prov.footer_html(p)
    assert p["commit"][:10] in html and "uncommitted changes in 1 file" in html and 'data-dirty="true"' in html


def test_outside_git_and_default_profile(tmp_path, monkeypatch):
    monkeypatch.delenv("COMPANION_PROFILE", raising=False)
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    p = prov.provenance(tmp_path)
    assert p["commit"] == "unknown" and p["dirty"] == "unknown" and p["lock"] == "missing"
    assert p["profile"] == "full"
    assert "tree state unknown" in prov.footer_html(p)
