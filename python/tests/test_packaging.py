# SPDX-License-Identifier: MIT
# `pip install ./python` works offline (nothing to download: the build backend is in the repository),
# the wheel holds the package with its py.typed, and the versions agree.
from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tomllib
import zipfile

import acceld

PYTHON_DIR = pathlib.Path(__file__).resolve().parents[1]


def test_pip_installs_the_package_offline_into_a_venv(tmp_path):
    # A venv without a pip of its own (installing one takes longer than the rest of the test): the
    # system's pip installs into it (--python), as the venv's own would.
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PYTHONPATH": ""}
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-index", "--quiet",
                    str(PYTHON_DIR)], check=True, env=env, cwd=tmp_path)
    out = subprocess.run([str(python), "-c", "import acceld, importlib.metadata as m; "
                          "print(acceld.__file__); print(m.version('acceld'))"],
                         check=True, env=env, cwd=tmp_path, capture_output=True, text=True).stdout.split()
    assert out[0].startswith(str(venv)), "imported from the venv, not the source tree"
    assert out[1] == acceld.__version__


def test_the_wheel_holds_the_package_and_its_metadata(tmp_path):
    sys.path.insert(0, str(PYTHON_DIR / "backend"))
    try:
        import acceld_build
    finally:
        sys.path.pop(0)
    name = acceld_build.build_wheel(str(tmp_path))
    assert name == f"acceld-{acceld.__version__}-py3-none-any.whl"
    with zipfile.ZipFile(tmp_path / name) as wheel:
        names = set(wheel.namelist())
        metadata = wheel.read(f"acceld-{acceld.__version__}.dist-info/METADATA").decode()
    assert {"acceld/__init__.py", "acceld/client.py", "acceld/aio.py", "acceld/py.typed"} <= names
    assert not any("__pycache__" in n for n in names)
    assert "Requires-Python: >=3.11" in metadata
    # Built twice, the same bytes (no timestamps).
    again = tmp_path / "again"
    again.mkdir()
    acceld_build.build_wheel(str(again))
    assert (again / name).read_bytes() == (tmp_path / name).read_bytes()


def test_the_versions_agree():
    with open(PYTHON_DIR / "pyproject.toml", "rb") as f:
        project = tomllib.load(f)["project"]
    assert project["version"] == acceld.__version__
    if "ACCELD_VERSION" in os.environ:  # CTest passes the project's
        assert acceld.__version__ == os.environ["ACCELD_VERSION"]
