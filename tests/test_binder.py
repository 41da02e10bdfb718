"""The Binder environment: binder/requirements.txt in a fresh virtual environment runs the quickstart."""

import os
import subprocess
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_binder_requirements_run_the_quickstart(tmp_path):
    env_dir = tmp_path / "binder-env"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    run = lambda *a: subprocess.run([str(py), *a], check=True, capture_output=True, text=True,  # noqa: E731
                                    timeout=1500, cwd=ROOT)
    run("-m", "pip", "install", "-q", "-r", str(ROOT / "binder" / "requirements.txt"))
    run("-m", "pip", "install", "-q", "--no-deps", str(ROOT))  # what binder/postBuild does
    work = tmp_path / "nb"
    work.mkdir()
    out = subprocess.run([str(py), "-m", "nbconvert", "--to", "notebook", "--execute",
                          "--ExecutePreprocessor.timeout=600", "--ExecutePreprocessor.kernel_name=python3",
                          "--output-dir", str(work), str(ROOT / "notebooks" / "00_quickstart.ipynb")],
                         capture_output=True, text=True, timeout=1500, cwd=work,
                         env={**os.environ, "JUPYTER_PATH": str(env_dir / "share" / "jupyter")})
    assert out.returncode == 0, out.stderr[-2000:]
    assert (work / "00_quickstart.ipynb").is_file()
