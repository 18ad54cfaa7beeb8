# SPDX-License-Identifier: MIT
"""The PEP 517 build backend of the acceld package, standard library only: the package is pure Python,
and a backend that needs nothing from an index lets `pip install ./python` work offline (pip's build
isolation would otherwise download setuptools). It reads [project] from pyproject.toml and builds a
py3-none-any wheel, an sdist and an editable wheel.

Run as a script it installs the package into a directory, as the Debian package needs it:
    python3 acceld_build.py install DESTDIR/usr/lib/python3/dist-packages
"""

from __future__ import annotations

import base64
import hashlib
import io
import os
import sys
import tarfile
import time
import tomllib
import zipfile
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parent.parent
# Reproducible archives: SOURCE_DATE_EPOCH when set, else the earliest time a zip file can hold.
_EPOCH = int(os.environ.get("SOURCE_DATE_EPOCH", "315532800"))


def _project() -> dict[str, Any]:
    with open(ROOT / "pyproject.toml", "rb") as f:
        data = tomllib.load(f)
    project = data["project"]
    project["_build"] = data.get("tool", {}).get("acceld-build", {})
    return project


def _dist_name(project: dict[str, Any]) -> str:
    return f"{project['name'].replace('-', '_')}-{project['version']}"


def metadata_text(project: dict[str, Any]) -> str:
    """The core metadata (METADATA / PKG-INFO), version 2.1."""
    lines = [
        "Metadata-Version: 2.1",
        f"Name: {project['name']}",
        f"Version: {project['version']}",
        f"Summary: {project['description']}",
    ]
    for author in project.get("authors", []):
        lines.append(f"Author: {author['name']}")
    if "license" in project:
        lines.append(f"License: {project['license']['text']}")
    for classifier in project.get("classifiers", []):
        lines.append(f"Classifier: {classifier}")
    lines.append(f"Requires-Python: {project['requires-python']}")
    body = ""
    if "readme" in project:
        lines.append("Description-Content-Type: text/markdown")
        body = (ROOT / project["readme"]).read_text(encoding="utf-8")
    return "\n".join(lines) + "\n\n" + body


def _package_files(project: dict[str, Any]) -> Iterator[tuple[str, Path]]:
    """(name in the wheel, file) for every file of the package, sorted, without caches."""
    source = ROOT / project["_build"].get("source", "src")
    package = source / project["_build"].get("package", project["name"])
    for path in sorted(package.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            yield path.relative_to(source).as_posix(), path


def _dist_info(project: dict[str, Any], record_entries: list[tuple[str, bytes]]) -> list[tuple[str, bytes]]:
    info = f"{_dist_name(project)}.dist-info"
    files = [
        (f"{info}/METADATA", metadata_text(project).encode()),
        (f"{info}/WHEEL", b"Wheel-Version: 1.0\nGenerator: acceld_build\nRoot-Is-Purelib: true\nTag: py3-none-any\n"),
        (f"{info}/top_level.txt", (project["_build"].get("package", project["name"]) + "\n").encode()),
    ]
    record = io.StringIO()
    for name, data in record_entries + files:
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        record.write(f"{name},sha256={digest},{len(data)}\n")
    record.write(f"{info}/RECORD,,\n")
    return files + [(f"{info}/RECORD", record.getvalue().encode())]


def _write_wheel(directory: str, entries: list[tuple[str, bytes]], project: dict[str, Any]) -> str:
    name = f"{_dist_name(project)}-py3-none-any.whl"
    with zipfile.ZipFile(Path(directory) / name, "w", zipfile.ZIP_DEFLATED) as wheel:
        for arcname, data in entries + _dist_info(project, entries):
            info = zipfile.ZipInfo(arcname, date_time=_zip_time())
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            wheel.writestr(info, data)
    return name


def _zip_time() -> tuple[int, int, int, int, int, int]:
    t = time.gmtime(max(_EPOCH, 315532800))
    return (t.tm_year, t.tm_mon, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec)


# ----- PEP 517 / PEP 660 hooks -------------------------------------------------------------------


def get_requires_for_build_wheel(config_settings: dict[str, Any] | None = None) -> list[str]:
    return []


def get_requires_for_build_sdist(config_settings: dict[str, Any] | None = None) -> list[str]:
    return []


def get_requires_for_build_editable(config_settings: dict[str, Any] | None = None) -> list[str]:
    return []


def prepare_metadata_for_build_wheel(metadata_directory: str, config_settings: dict[str, Any] | None = None) -> str:
    project = _project()
    info = Path(metadata_directory) / f"{_dist_name(project)}.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    for arcname, data in _dist_info(project, []):
        if not arcname.endswith("/RECORD"):
            (info / arcname.split("/", 1)[1]).write_bytes(data)
    return info.name


def build_wheel(wheel_directory: str, config_settings: dict[str, Any] | None = None,
                metadata_directory: str | None = None) -> str:
    project = _project()
    entries = [(name, path.read_bytes()) for name, path in _package_files(project)]
    return _write_wheel(wheel_directory, entries, project)


def build_editable(wheel_directory: str, config_settings: dict[str, Any] | None = None,
                   metadata_directory: str | None = None) -> str:
    project = _project()
    source = (ROOT / project["_build"].get("source", "src")).as_posix()
    entries = [(f"_{project['name'].replace('-', '_')}_editable.pth", (source + "\n").encode())]
    return _write_wheel(wheel_directory, entries, project)


def build_sdist(sdist_directory: str, config_settings: dict[str, Any] | None = None) -> str:
    project = _project()
    base = _dist_name(project)
    name = f"{base}.tar.gz"
    files = [("pyproject.toml", ROOT / "pyproject.toml"), ("backend/acceld_build.py", Path(__file__))]
    if "readme" in project:
        files.append((project["readme"], ROOT / project["readme"]))
    source = project["_build"].get("source", "src")
    files += [(f"{source}/{n}", p) for n, p in _package_files(project)]
    with tarfile.open(Path(sdist_directory) / name, "w:gz", format=tarfile.PAX_FORMAT) as tar:
        pkg_info = metadata_text(project).encode()
        for arcname, data in [("PKG-INFO", pkg_info)] + [(n, p.read_bytes()) for n, p in files]:
            info = tarfile.TarInfo(f"{base}/{arcname}")
            info.size, info.mtime, info.mode = len(data), _EPOCH, 0o644
            tar.addfile(info, io.BytesIO(data))
    return name


# ----- installing into a directory (the Debian package) -----------------------------------------


def install(target: Path) -> None:
    """The package and its .dist-info under `target`: METADATA and WHEEL, without RECORD (dpkg, not
    pip, owns an installed package) or top_level.txt (an egg-era file nothing reads)."""
    project = _project()
    entries = [(name, path.read_bytes()) for name, path in _package_files(project)]
    for arcname, data in entries + _dist_info(project, entries):
        if arcname.endswith(("/RECORD", "/top_level.txt")):
            continue
        out = target / arcname
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(data)
        out.chmod(0o644)


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "install":
        sys.exit("usage: acceld_build.py install DIRECTORY")
    install(Path(sys.argv[2]))
