"""The student copies (make student): somewhere to work, no answers, no answer given away."""

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
ITEM = re.compile(r"^(\d+)\.\s", flags=re.M)


def _load_script():
    spec = importlib.util.spec_from_file_location("student", ROOT / "scripts" / "student.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


student = _load_script()


def _source(cell):
    return "".join(cell["source"])


def _by_id(nb):
    return {c["id"]: c for c in nb["cells"]}


def _exercises_start(cells):
    return next(i for i, c in enumerate(cells) if c["cell_type"] == "markdown"
                and student.EXERCISES.search(_source(c)))


@pytest.fixture(scope="module")
def copies(tmp_path_factory):
    """What `make student` writes, run as the Makefile runs it (a script, stdlib only)."""
    out = tmp_path_factory.mktemp("student")
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "student.py"), "--out",
                           str(out)], capture_output=True, text=True, check=True)
    assert "make lab LAB_DIR=" in done.stdout
    return out


def _pair(copies, path):
    original = json.loads(path.read_text(encoding="utf-8"))
    copy = json.loads((copies / path.name).read_text(encoding="utf-8"))
    return original, copy


def test_one_copy_per_notebook(copies):
    assert sorted(p.name for p in copies.iterdir()) == [p.name for p in NOTEBOOKS]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_copy_is_a_valid_notebook_with_unique_cell_ids(copies, path):
    nb = nbformat.read(copies / path.name, as_version=4)
    nbformat.validate(nb)
    ids = [c.id for c in nb.cells]
    assert len(ids) == len(set(ids))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_answers_anywhere(copies, path):
    _, copy = _pair(copies, path)
    cells = copy["cells"]
    for cell in cells:
        assert not student.ANSWER.search(_source(cell)), _source(cell)[:80]
    for cell in cells[_exercises_start(cells):]:
        assert "<details>" not in _source(cell) and "</details>" not in _source(cell)
    assert "widgets" not in copy["metadata"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_each_exercise_is_followed_by_an_empty_code_cell(copies, path):
    original, copy = _pair(copies, path)
    heading = original["cells"][_exercises_start(original["cells"])]
    # the numbered items of the teacher's single exercises cell, without their answers
    questions = ITEM.findall(student.DETAILS.sub("", _source(heading)))
    assert len(questions) >= 2
    cells = copy["cells"]
    start = _exercises_start(cells)
    assert cells[start]["id"] == heading["id"]
    assert _source(cells[start]).startswith("## Exercises")
    assert not ITEM.search(_source(cells[start]))                # the heading alone
    tail = cells[start + 1:]
    assert len(tail) == 2 * len(questions) + 1                   # pairs, then the versions
    for n, (text, work) in enumerate(zip(tail[0:-1:2], tail[1::2], strict=True), start=1):
        assert text["cell_type"] == "markdown" and _source(text).startswith(f"{n}. ")
        assert work["cell_type"] == "code"
        assert work["source"] == [] and work["outputs"] == [] and work["execution_count"] is None
    versions = tail[-1]
    assert versions["cell_type"] == "code" and "pl.versions()" in _source(versions)
    assert versions == original["cells"][-1]                     # kept as it is


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_exercise_text_is_kept_but_for_the_answers(copies, path):
    original, copy = _pair(copies, path)
    cells = copy["cells"]
    start = _exercises_start(cells)
    split = "\n\n".join(_source(c) for c in cells[start:] if c["cell_type"] == "markdown")
    heading = original["cells"][_exercises_start(original["cells"])]
    without = re.sub(r"\n{3,}", "\n\n", student.DETAILS.sub("", _source(heading))).rstrip("\n")
    assert split == without


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_listed_outputs_are_cleared_and_the_rest_kept(copies, path):
    original, copy = _pair(copies, path)
    listed = {e["cell"]: e for e in student.CLEARED.get(path.stem, [])}
    before, after = _by_id(original), _by_id(copy)
    for cell_id, entry in listed.items():       # a lesson sentence that states an answer
        if entry["outputs"] == "text":
            old, new = entry["replace"]
            assert old in "".join(before[cell_id]["source"])
            text = "".join(after[cell_id]["source"])
            assert old not in text and new in text
    for cell_id, cell in before.items():
        if cell["cell_type"] != "code" or not cell["outputs"]:
            continue
        kept = after[cell_id]["outputs"]
        if cell_id not in listed:
            assert kept == cell["outputs"], f"{cell_id}: an output not listed was changed"
        elif listed[cell_id]["outputs"] == "all":
            assert kept == [] and after[cell_id]["execution_count"] is None
        else:                                                     # "table"
            assert kept == [o for o in cell["outputs"] if o["output_type"] != "execute_result"]
            assert kept != cell["outputs"]
    for cell_id, entry in listed.items():                         # the list stays meaningful
        if entry["outputs"] == "text":
            continue
        outputs = before[cell_id]["outputs"]
        assert outputs, f"{cell_id} has no stored output to clear"
        if entry["outputs"] == "table":
            assert any(o["output_type"] == "execute_result" for o in outputs)
        assert after[cell_id]["source"] == before[cell_id]["source"]   # the code stays


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_header_says_what_was_cleared_and_why(copies, path):
    original, copy = _pair(copies, path)
    first = next(i for i, c in enumerate(copy["cells"]) if c["cell_type"] == "markdown")
    assert copy["cells"][first] == original["cells"][first]      # the title cell unchanged
    note = _source(copy["cells"][first + 1])
    assert copy["cells"][first + 1]["cell_type"] == "markdown"
    assert note.startswith("**Student copy.**") and "empty code cell" in note
    entries = student.CLEARED.get(path.stem, [])
    if not entries:
        assert "No stored output of this notebook was cleared." in note
    else:
        assert "run the cell to see it" in note
        assert note.count("\n* ") == len(entries)
        for entry in entries:
            assert entry["what"][1:] in note and entry["why"] in note
            code = _by_id(original)[entry["cell"]]
            first_line = next(line.strip() for line in _source(code).splitlines()
                              if line.strip() and not line.lstrip().startswith("#"))
            assert first_line[:40] in note                          # where to find it


def test_the_list_of_cleared_outputs_names_real_notebooks_and_cells():
    stems = {p.stem for p in NOTEBOOKS}
    assert set(student.CLEARED) <= stems
    for stem, entries in student.CLEARED.items():
        cells = _by_id(json.loads((ROOT / "notebooks" / f"{stem}.ipynb").read_text()))
        for entry in entries:
            if entry["outputs"] == "text":           # a sentence replaced in a markdown cell
                assert set(entry) == {"cell", "outputs", "replace", "what", "why"}
                assert cells[entry["cell"]]["cell_type"] == "markdown"
                assert entry["replace"][0] in "".join(cells[entry["cell"]]["source"])
                continue
            assert set(entry) == {"cell", "outputs", "what", "why"}
            assert entry["outputs"] in ("all", "table")
            assert cells[entry["cell"]]["cell_type"] == "code"
    # the example the teacher gave: notebook 07's table of the critical gain per delay
    assert any(e["cell"] == "cell-18" for e in student.CLEARED["07_dead_time_root_locus"])


def test_a_listed_cell_that_is_gone_stops_the_script():
    nb = {"cells": [{"cell_type": "markdown", "id": "a", "metadata": {}, "source": ["# T"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    entry = {"cell": "gone", "outputs": "all", "what": "x", "why": "y"}
    with pytest.raises(SystemExit, match="gone"):
        student.clear_outputs(nb, [entry], "01_x")


def test_misnumbered_exercises_stop_the_script():
    cell = {"cell_type": "markdown", "id": "e", "metadata": {},
            "source": ["## Exercises\n\n1. One.\n\n3. Three?"]}
    with pytest.raises(SystemExit, match="numbered"):
        student.split_exercises(cell)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_exercise_commands_work_from_the_notebooks_own_folder(path):
    # student/ and notebooks/ are both one level below the repository: a command must not
    # name notebooks/ and must call papermill from the project's environment
    cell = json.loads(path.read_text())["cells"]
    heading = _source(cell[_exercises_start(cell)])
    questions = student.DETAILS.sub("", heading)
    assert "notebooks/" not in questions
    for match in re.finditer(r"\S*papermill\b[^`\n]*", questions):
        command = match.group(0)
        assert command.startswith("../.venv/bin/papermill "), command
        assert f" {path.name} out.ipynb " in command, command
