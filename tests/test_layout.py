"""The shape of the package: folders that follow the paper, each module small, public
helpers, and a plain install that carries the data."""

import ast
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "paperlib"
MODULES = sorted(PACKAGE.rglob("*.py"))


def _relative(path):
    return path.relative_to(ROOT).as_posix()


def test_few_modules_at_the_top_and_folders_for_the_story():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    folders = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file())
    assert len(top) <= 6, top
    assert {"robot", "identify", "prediction", "orientation", "position", "studies",
            "figures", "datasets"} <= set(folders)


@pytest.mark.parametrize("path", MODULES, ids=_relative)
def test_each_module_is_small_and_names_its_public_names(path):
    text = path.read_text()
    assert len(text.splitlines()) <= 650, "split the module by idea"
    tree = ast.parse(text)
    if path.name != "__main__.py":
        assert any(isinstance(node, ast.Assign)
                   and any(getattr(t, "id", None) == "__all__" for t in node.targets)
                   for node in tree.body), "__all__ is missing"


@pytest.mark.parametrize("path", MODULES, ids=_relative)
def test_no_module_imports_another_modules_private_name(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.level or "paperlib" in (node.module or "")):
            private = [a.name for a in node.names if a.name.startswith("_")
                       and not a.name.startswith("__")]
            assert not private, f"line {node.lineno} imports {private}: make it public"
            assert not any(part.startswith("_") and part != "__main__"
                           for part in (node.module or "").split(".")), node.module


def test_pyproject_lists_every_folder_of_the_package():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    folders = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")}
    assert folders <= listed, sorted(folders - listed)


def test_a_plain_install_finds_the_shipped_data(tmp_path):
    """The wheel carries data/ as paperlib/data, and datasets.load finds it elsewhere."""
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "--wheel-dir", str(wheels), str(ROOT)],
                   check=True, capture_output=True, cwd=tmp_path)
    (wheel,) = wheels.glob("paperlib-*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        archive.extractall(site)
    assert "paperlib/data/prbs_identification.csv" in names
    assert "paperlib/data/studies/studies.json" in names
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import paperlib, paperlib.datasets as d\n"
            "data = d.load('prbs_identification')\n"
            "print(paperlib.__file__)\nprint(d.DATA)\nprint(len(data), list(data.columns))")
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, cwd=elsewhere, env=env).stdout.splitlines()
    assert out[0].startswith(str(site)), "the installed copy, not the checkout"
    assert out[1] == str(site / "paperlib" / "data")
    assert out[2].endswith("['t', 'u1', 'u2', 'x', 'y', 'theta']")


#: The layers of the README's picture: a room imports rooms of its layer or below.
LAYERS = {"model": 0, "paper": 0, "signals": 0, "lazy": 0, "batches": 0, "robot": 0,
          "datasets": 0,
          "prediction": 1, "identify": 2, "orientation": 2, "position": 2, "studies": 3,
          "figures": 4}
#: Imports made at call time that the layering allows: RobotModel.predict runs the one
#: k-step recursion of prediction.kstep.
ALLOWED = {("model", "prediction")}


def _imported_rooms(path):
    parts = path.relative_to(PACKAGE).parts
    package = ["paperlib", *parts[:-1]]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = base + (node.module.split(".") if node.module else [])
                names = [target + [a.name] for a in node.names] if not node.module else [target]
            elif (node.module or "").startswith("paperlib."):
                names = [node.module.split(".")]
            else:
                continue
            for name in names:
                if len(name) > 1:
                    yield name[1].removesuffix(".py")


@pytest.mark.parametrize("path", [p for p in MODULES if p.parent != PACKAGE
                                  or p.name != "__init__.py"], ids=_relative)
def test_a_room_imports_only_its_layer_or_below(path):
    parts = path.relative_to(PACKAGE).parts
    room = parts[0].removesuffix(".py")
    for other in _imported_rooms(path):
        if other in LAYERS and other != room and (room, other) not in ALLOWED:
            assert LAYERS[other] <= LAYERS[room], f"{room} (layer {LAYERS[room]}) imports {other}"


@pytest.mark.parametrize("package", ["paperlib.datasets", "paperlib.studies"])
def test_the_command_lines_run_as_modules(package):
    out = subprocess.run([sys.executable, "-m", package, "--help"], capture_output=True,
                         text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert f"python -m {package}" in out.stdout


def _resolves(dotted):
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


def test_every_current_path_the_readme_names_exists():
    """Each ``paperlib.X`` of the README resolves, but the old paths of the move table."""
    import re

    text = (ROOT / "README.md").read_text()
    start = text.index("### Where the old paths went")
    end = text.index("\n## ", start)
    rows = [line.split("|")[2] for line in text[start:end].splitlines()
            if line.startswith("| `")]
    current = text[:start] + "\n".join(rows) + text[end:]
    names = set(re.findall(r"`(paperlib(?:\.\w+)+)", current))
    assert names, "the README names no paperlib path"
    missing = sorted(n for n in names if not _resolves(n))
    assert not missing, missing
