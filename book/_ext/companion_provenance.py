"""Sphinx extension of the companion: every page says what built it.

A footer line on every HTML page (the chapters, the glossary, the index and the
search page alike) names the git commit of the checkout and whether its tree had
uncommitted changes, the SHA-256 digest of ``environment.lock`` (its first 12 hex
digits), the profile (``$COMPANION_PROFILE``, default ``full``), the build date and the
machine. Everything is read once, when the builder starts, from the source folder:
no network. The same values sit in ``data-`` attributes of the footer's element, which
the browser test (``tests/browser/test_pages.py``) checks against the checkout.

It goes into sphinx-book-theme's ``extra_footer`` slot (after anything set in
``_config.yml``'s ``html.extra_footer``), through the ``html-page-context`` event.
"""

from __future__ import annotations

import hashlib
import html
import os
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path

LOCK = "environment.lock"
PROFILE_VAR, PROFILE_DEFAULT = "COMPANION_PROFILE", "full"
SEED_VAR = "COMPANION_SEED"   # the pipeline seed (companion.pipeline.profiles.pipeline_seed), named when not 0


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def provenance(root: Path) -> dict[str, str]:
    """What built the book in ``root``: commit, tree state, lock digest, profile, date, machine."""
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain") if commit else None
    changed = len(status.splitlines()) if status else 0
    lock = root / LOCK
    digest = hashlib.sha256(lock.read_bytes()).hexdigest()[:12] if lock.is_file() else "missing"
    profile = os.environ.get(PROFILE_VAR, "").strip() or PROFILE_DEFAULT
    epoch = os.environ.get("SOURCE_DATE_EPOCH")  # the reproducible-builds convention
    when = datetime.fromtimestamp(int(epoch), timezone.utc) if epoch else datetime.now(timezone.utc)
    return {
        "commit": commit or "unknown",
        "short": commit[:10] if commit else "unknown",
        "dirty": "unknown" if status is None else str(changed > 0).lower(),
        "changed": str(changed),
        "lock": digest,
        "profile": profile,
        "seed": os.environ.get(SEED_VAR, "").strip() or "0",
        "built": when.strftime("%Y-%m-%d %H:%M UTC"),
        "cpus": str(os.cpu_count()),
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def footer_html(p: dict[str, str]) -> str:
    e = {k: html.escape(v, quote=True) for k, v in p.items()}
    files = "1 file" if p["changed"] == "1" else f"{e['changed']} files"
    tree = {"false": "clean tree", "true": f"uncommitted changes in {files}", "unknown": "tree state unknown"}[p["dirty"]]
    attrs = " ".join(f'data-{k}="{e[k]}"' for k in ("commit", "dirty", "lock", "profile", "seed", "built", "cpus", "platform"))
    return (
        f'<div class="companion-provenance" {attrs}>'
        f'Built from commit <code title="{e["commit"]}">{e["short"]}</code> ({tree}), '
        f'<code>{LOCK}</code> sha256 <code>{e["lock"]}</code>, '
        f'profile <code>{e["profile"]}</code>'
        + ("" if p.get("seed", "0") == "0" else f', pipeline seed <code>{e["seed"]}</code>')
        + f', on {e["built"]}, '
        f'{e["cpus"]} CPUs, {e["platform"]}, Python {e["python"]}.'
        "</div>"
    )


def _record(app):
    app.companion_footer = footer_html(provenance(Path(app.srcdir)))


def _add_footer(app, pagename, templatename, context, doctree):
    footer = getattr(app, "companion_footer", None)
    if footer:
        context["theme_extra_footer"] = (context.get("theme_extra_footer") or "") + footer


def _plain_status_glyphs() -> None:
    """myst-nb's execution table ({nb-exec-table}) marks a chapter's status with ✅ / ❌,
    emoji that the fonts of a plain Debian Chromium (and many readers' systems) do not
    have; ✓ / ✗ (in DejaVu Sans) say the same."""
    from myst_nb.ext import execution_tables

    execution_tables._key2transform["succeeded"] = lambda x: "✓" if x is True else "✗"


def setup(app):
    _plain_status_glyphs()
    app.connect("builder-inited", _record)
    app.connect("html-page-context", _add_footer)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
