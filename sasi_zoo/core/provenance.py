"""Where a result came from: the git commit of the checkout the package runs from."""

from __future__ import annotations

import subprocess
from pathlib import Path


def git_commit(repo: str | Path | None = None) -> str | None:
    """The checked-out commit of ``repo`` (default: the sasi_zoo checkout), with ``+dirty`` when tracked
    files have local changes; None outside git."""
    repo = Path(repo) if repo is not None else Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        )
        if commit.returncode != 0:
            return None
        status = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return commit.stdout.strip() + ("+dirty" if status.stdout.strip() else "")
