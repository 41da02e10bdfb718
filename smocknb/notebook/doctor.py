"""Report the versions of the widget stack, whether the pythreejs front end is installed and which sparse
Cholesky the optimizer and the preview will use."""

from __future__ import annotations

import importlib.metadata as md
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any


def _version(name: str) -> str:
    try:
        return md.version(name)
    except md.PackageNotFoundError:
        return "not installed"


def _labextensions() -> dict[str, bool]:
    """Installed JupyterLab extensions (from ``jupyter labextension list``), or {} when that fails."""
    exe = shutil.which("jupyter", path=str(Path(sys.executable).parent)) or shutil.which("jupyter")
    if exe is None:
        return {}
    try:
        out = subprocess.run([exe, "labextension", "list"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return {}
    text = out.stdout + out.stderr
    found = {}
    for line in text.splitlines():
        parts = line.split()
        if parts and ("threejs" in parts[0] or "widgets" in parts[0]):
            found[parts[0]] = "enabled" in line and "OK" in line
    return found


def doctor(as_dict: bool = False) -> dict | None:
    """Print the widget-stack versions (pythreejs 2.4.2, ipywidgets 8.x and JupyterLab 4.x are what smocknb
    is tested with), whether the pythreejs front end is installed in this environment's JupyterLab, and
    whether ``cholespy`` (CHOLMOD, the optimizer's and the preview's factorization) is there."""
    info: dict[str, Any] = {
        "python": sys.version.split()[0],
        "smocknb": _version("smocknb"),
        "ipywidgets": _version("ipywidgets"),
        "pythreejs": _version("pythreejs"),
        "jupyterlab": _version("jupyterlab"),
        "jupyterlab_widgets": _version("jupyterlab_widgets"),
        "ipykernel": _version("ipykernel"),
        "matplotlib": _version("matplotlib"),
        "cholespy": _version("cholespy"),
        "labextensions": _labextensions(),
    }
    problems = []
    if not info["ipywidgets"].startswith("8."):
        problems.append("ipywidgets should be 8.x (pip install 'ipywidgets>=8,<9')")
    if info["pythreejs"] == "not installed":
        problems.append("pythreejs is missing (pip install 'smocknb[notebook]')")
    if info["jupyterlab"] != "not installed" and not any("threejs" in k and ok for k, ok in
                                                         info["labextensions"].items()):
        problems.append("the jupyter-threejs front end is not enabled in JupyterLab: reinstall pythreejs in the "
                        "environment that runs JupyterLab, then restart it")
    if info["cholespy"] == "not installed":
        problems.append("cholespy is missing: optimize and the preview fall back to SuperLU, which is slower on large "
                        "patterns (pip install 'cholespy>=2.1')")
    info["problems"] = problems
    if as_dict:
        return info
    print(json.dumps({k: v for k, v in info.items() if k != "problems"}, indent=2))  # noqa: T201
    print("OK: the widget stack looks right." if not problems else "Problems:\n- " + "\n- ".join(problems))  # noqa: T201
    return None
