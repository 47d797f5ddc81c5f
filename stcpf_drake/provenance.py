"""Where a result came from: the package's version, Drake's, the git commit of the package's
checkout (when it runs from one), the date and the command line."""
from __future__ import annotations

import datetime
import importlib.metadata
import platform
import subprocess
from pathlib import Path


def _version(distribution: str) -> str:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


__version__ = _version("stcpf-drake")
DRAKE_VERSION = _version("drake")


def git_commit() -> dict | None:
    """{"commit", "dirty"} of the git checkout holding this package, or None when it is not
    in one (an installed wheel) or git is missing. `dirty`: tracked files differ from it."""
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                 "--untracked-files=no"], check=True, capture_output=True,
                                text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": bool(status.strip())}


def provenance(command: str | None = None) -> dict:
    """The `provenance` entry of summary.json; `command` is the command line, if any."""
    git = git_commit()
    return {"stcpf_drake": __version__, "drake": DRAKE_VERSION,
            "python": platform.python_version(),
            "git_commit": git["commit"] if git else None,
            "git_dirty": git["dirty"] if git else None,
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command": command}
