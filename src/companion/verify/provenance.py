"""What made a results file (the commit, the numerics, the code digest of the racing chain)
and which committed files were made by other code than this build's."""

from __future__ import annotations

import json
from pathlib import Path

from companion.pipeline import numerics, profiles
from companion.pipeline.artifacts import REPO
from companion.verify.files import paths


def provenance() -> dict[str, str]:
    """What made a results file: the commit (and whether the tree had uncommitted
    changes), the date, the numerics fingerprint and the code digest of the racing chain
    (:func:`companion.studies.draws.code`), which :func:`stale` compares with the code."""
    import subprocess
    import time

    def git(*args):
        try:
            out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no")) if commit else None
    return {"commit": commit or "unknown", "uncommitted changes": dirty,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "numerics": numerics.fingerprint(),
            "code": _code()}


def _code() -> str:
    from companion.studies import draws

    return draws.code()


def file_code(doc: dict) -> str | None:
    """The code digest a results file was made by: a draws file's draws' one digest, else
    its provenance's (a reference file); None where it has none."""
    from companion.studies import draws

    if isinstance(doc.get("draws"), list) and doc["draws"]:
        return draws.file_code(doc)
    return doc.get("provenance", {}).get("code")


def stale(config: profiles.Config) -> list[str]:
    """One line for each results file of the profile (reference and draws, every numerics
    kind) that cannot be used as it is: made by code other than this build's
    (:func:`companion.studies.draws.code`), or unreadable. Each line names the file and
    the command that writes it anew; empty when every file is current."""
    from companion.studies import draws

    here, lines = draws.code(), []
    for p in paths(config) + draws.files(config):
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError) as e:
            lines.append(f"{p.name} cannot be read ({type(e).__name__}): " + _remedy(p, config))
            continue
        made = file_code(doc)
        if made != here:
            lines.append(f"{p.name} was made by other code (digest {made}; this code is {here}): "
                         + _remedy(p, config))
    return lines


def _remedy(p: Path, config: profiles.Config) -> str:
    kind = p.stem.split("-", 2)[-1]
    ours = kind == numerics.kind()
    if p.name.startswith("draws-"):
        command = "make draws" if config.profile == "full" else f"python -m companion draws --profile {config.profile}"
    else:
        command = f"python -m companion check --profile {config.profile} --update"
    return f"run {command}" + ("" if ours else f" on a machine of numerics kind {kind}, or delete the file")
