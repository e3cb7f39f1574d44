"""The notebooks keep the template that makes them parameterisable, comparable and teachable."""

import ast
import json
import re
from pathlib import Path

import papermill
import pytest

FOLDER = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(FOLDER.glob("[0-9][0-9]_*.ipynb"))
MACHINE_PATH = re.compile(r"(/work/|/tmp/|/root/|/home/\w+/)")


def _cells(path):
    return json.loads(path.read_text())["cells"]


def _source(cell):
    return "".join(cell["source"])


def test_the_notebooks_are_numbered_in_teaching_order():
    names = [p.name[:2] for p in NOTEBOOKS]
    assert names == ["01", "02", "03", "04", "05", "06", "07", "08", "09", "10",
                     "11", "12", "13"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_one_parameters_cell_after_the_setup_cell(path):
    cells = _cells(path)
    code = [c for c in cells if c["cell_type"] == "code"]
    tagged = [i for i, c in enumerate(code) if "parameters" in c["metadata"].get("tags", [])]
    assert len(tagged) == 1, "exactly one cell tagged 'parameters' (papermill injects after it)"
    assert "pl.setup()" in _source(code[0])
    assert tagged[0] <= 2


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_ends_with_exercises_and_ignored_versions(path):
    cells = _cells(path)
    assert "nbval-ignore-output" in cells[-1]["metadata"].get("tags", [])
    assert "pl.versions()" in _source(cells[-1])
    exercises = [c for c in cells if c["cell_type"] == "markdown" and "Exercises" in _source(c)]
    assert exercises, "an Exercises section"
    assert _source(exercises[-1]).count("<details>") >= 2


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_test_markers_are_cell_tags_not_code_the_reader_sees(path):
    for cell in _cells(path):
        assert "NBVAL" not in _source(cell), f"an nbval marker in the code: {_source(cell)[:60]}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_outputs_are_clean_and_in_order(path):
    code = [c for c in _cells(path) if c["cell_type"] == "code" and _source(c).strip()]
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1))
    for cell in code:
        for out in cell["outputs"]:
            assert out["output_type"] != "error"
            assert out.get("name") != "stderr", f"stderr output in: {_source(cell)[:60]}"
            assert not MACHINE_PATH.search(json.dumps(out)), "a machine path in an output"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_papermill_sees_every_parameter(path):
    cell = next(c for c in _cells(path) if "parameters" in c["metadata"].get("tags", []))
    assigned = {t.id for node in ast.parse(_source(cell)).body if isinstance(node, ast.Assign)
                for t in node.targets if isinstance(t, ast.Name)}
    assert assigned, "the parameters cell assigns something"
    assert set(papermill.inspect_notebook(str(path))) == assigned


CODE_LINE_LENGTH = 88   # a book column and a projector; ruff's E501 is off for notebooks


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_code_lines_fit_a_book_column(path):
    long = [f"{path.name}, cell {index} (id {cell.get('id', '?')}), line {number}: "
            f"{len(line)} characters: {line.strip()[:60]}"
            for index, cell in enumerate(_cells(path)) if cell["cell_type"] == "code"
            for number, line in enumerate(_source(cell).splitlines(), 1)
            if len(line) > CODE_LINE_LENGTH]
    assert not long, (f"{len(long)} code lines longer than {CODE_LINE_LENGTH} characters "
                      "(ruff format --line-length 88, then split what is left):\n"
                      + "\n".join(long))
