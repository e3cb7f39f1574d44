"""The notebooks open unmodified in JupyterLab; the book and the student copies follow the files."""

import importlib.util
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _installed_kernelspec():
    """What `make venv` installs (ipykernel install --sys-prefix --name python3)."""
    path = Path(sys.prefix) / "share" / "jupyter" / "kernels" / "python3" / "kernel.json"
    if not path.exists():
        pytest.skip(f"no kernel installed in {sys.prefix} (run the tests from the venv)")
    return path, json.loads(path.read_text())


def test_jupyter_starts_the_kernel_make_venv_installs():
    from jupyter_client.kernelspec import KernelSpecManager

    path, _ = _installed_kernelspec()
    found = KernelSpecManager().get_kernel_spec("python3")
    assert Path(found.resource_dir).resolve() == path.parent.resolve()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_kernelspec_is_the_installed_one(path):
    _, spec = _installed_kernelspec()
    stored = json.loads(path.read_text())["metadata"]
    assert stored["kernelspec"] == {"display_name": spec["display_name"],
                                    "language": spec["language"], "name": "python3"}
    assert stored["language_info"]["name"] == "python"


def test_reproduce_writes_the_installed_kernelspec():
    _, spec = _installed_kernelspec()
    assert _script("reproduce").stored_kernelspec() == {
        "display_name": spec["display_name"], "language": spec["language"], "name": "python3"}


def _notebook(cells):
    return {"cells": cells, "metadata": {"widgets": {"state": {}}}, "nbformat": 4,
            "nbformat_minor": 5}


def _md(text):
    return {"cell_type": "markdown", "metadata": {}, "source": text.splitlines(keepends=True)}


def _code(text, outputs=()):
    return {"cell_type": "code", "metadata": {}, "execution_count": 3, "outputs": list(outputs),
            "source": text.splitlines(keepends=True)}


def test_student_copy_drops_answers_and_empties_exercise_cells():
    student = _script("student")
    out = [{"output_type": "stream", "name": "stdout", "text": ["42\n"]}]
    nb = _notebook([
        _md("# 01 · Title\n\n<details><summary>Answer</summary>\nhidden early\n</details>\n"),
        _code("x = 1\nprint(x)", out),
        _md("<details><summary>More</summary>\nkept: not an answer\n</details>"),
        _md("## Exercises\n\n1. Why?\n   <details><summary>Answer</summary>\n\n   Because.\n"
            "   </details>\n\n2. How?\n   <details><summary>Answer</summary>\n   So.\n"
            "   </details>"),
        _code("answer = 2 * 21\nanswer", out),
        _code("# NBVAL_IGNORE_OUTPUT\npl.versions()", out),
    ])
    copy = student.without_answers(nb)
    text = ["".join(c["source"]) for c in copy["cells"]]
    assert text[0] == "# 01 · Title"
    assert text[1] == "x = 1\nprint(x)" and copy["cells"][1]["outputs"] == out
    assert "kept: not an answer" in text[2]
    # the exercises cell is split: its heading, then each exercise and an empty code cell
    assert text[3:8] == ["## Exercises", "1. Why?", "", "2. How?", ""]
    assert [c["cell_type"] for c in copy["cells"][4:8]] == ["markdown", "code"] * 2
    assert text[8] == "" and copy["cells"][8]["outputs"] == []
    assert copy["cells"][8]["execution_count"] is None
    assert "pl.versions()" in text[9]
    assert "widgets" not in copy["metadata"]
    assert "Because" in "".join(nb["cells"][3]["source"])          # the original is untouched


def test_student_copies_of_every_notebook(tmp_path):
    student = _script("student")
    student.main(["--out", str(tmp_path)])
    assert sorted(p.name for p in tmp_path.iterdir()) == [p.name for p in NOTEBOOKS]
    for path in NOTEBOOKS:
        original = json.loads(path.read_text())
        copy = json.loads((tmp_path / path.name).read_text())
        ids = {c["id"] for c in original["cells"]}               # every cell kept, in order
        assert [c["id"] for c in copy["cells"] if c["id"] in ids] == [
            c["id"] for c in original["cells"]]
        start = next(i for i, c in enumerate(copy["cells"]) if c["cell_type"] == "markdown"
                     and "".join(c["source"]).startswith("## Exercises"))
        exercises = "".join("".join(c["source"]) for c in copy["cells"][start:]
                            if c["cell_type"] == "markdown")
        assert "<details>" not in exercises and "Answer" not in exercises
        assert "1." in exercises and "2." in exercises          # the questions stay


def test_book_parts_follow_the_notebook_numbers(tmp_path):
    book = _script("book")
    numbers = ("01", "03", "05", "06", "07", "08", "09", "10", "11", "12")
    paths = [tmp_path / f"{n}_x.ipynb" for n in numbers]
    toc = book.table_of_contents(paths)
    assert toc["root"] == "index"
    parts = {p["caption"]: [c["file"] for c in p["chapters"]] for p in toc["parts"]}
    captions = list(parts)
    assert parts[captions[0]] == ["notebooks/01_x", "notebooks/03_x", "notebooks/05_x",
                                  "notebooks/06_x"]
    assert "sections 2-3" in captions[0] and "sections 4-5" in captions[1]
    assert parts[captions[1]] == ["notebooks/07_x", "notebooks/08_x"]
    assert parts[captions[2]] == ["notebooks/09_x", "notebooks/10_x"]
    assert "section 6" in captions[2]
    assert parts[captions[3]] == ["notebooks/11_x", "notebooks/12_x"]
    assert parts["Results"] == ["summary", "ERRATA"]


def test_book_summary_page_holds_every_stored_table():
    book = _script("book")
    page = book.summary_page(NOTEBOOKS)
    for path in NOTEBOOKS:
        assert f"(notebooks/{path.stem}.ipynb)" in page
    # found from the outputs, whatever the cell that filled it (09 and 11 use helpers)
    assert all(book.stored_summary(p) is not None for p in NOTEBOOKS)
    assert page.count("<table") == len(NOTEBOOKS)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", page)
    assert cells and not [c for c in cells if c in ("NaN", "None", "nan")]
    assert "<th></th>" not in page                               # no row numbers


def test_book_summary_rows_from_a_pandas_table_with_row_numbers(tmp_path, monkeypatch):
    book = _script("book")
    monkeypatch.setattr(book, "FIGURES", tmp_path)
    html = ("<table><thead><tr><th></th><th>quantity</th><th>paper</th><th>ours</th>"
            "<th>unit</th><th>note</th></tr></thead><tbody><tr><th>0</th><td>gain</td>"
            "<td>NaN</td><td>None</td><td></td><td>a note cut by pa...</td></tr></tbody></table>")
    path = tmp_path / "05_x.ipynb"
    code = {"cell_type": "code", "metadata": {}, "source": ["rec.write()"],
            "outputs": [{"output_type": "execute_result", "metadata": {},
                         "data": {"text/html": [html], "text/plain": ["..."]}}]}
    path.write_text(json.dumps(_notebook([code])))
    row = dict(quantity="gain", paper="", ours="", unit="", note="a note cut by pa...")
    assert book.stored_summary(path) == [row]
    (tmp_path / "summary").mkdir()                    # the record of its last run: whole notes
    (tmp_path / "summary" / "05_x.json").write_text(json.dumps(
        [dict(quantity="gain", paper=None, ours=None, unit="", note="a note cut by pandas")]))
    assert book.stored_summary(path)[0]["note"] == "a note cut by pandas"
    table = book.summary_table(book.stored_summary(path))
    assert "NaN" not in table and "None" not in table and "a note cut by pandas" in table


def test_book_front_page_lists_every_chapter_by_part():
    book = _script("book")
    front = book.front_page(NOTEBOOKS)
    assert "<!-- chapters" not in front
    assert "make lab LAB_DIR=student" in front and "make student" in front
    for path in NOTEBOOKS:
        assert f"[{book.title_of(path)}](notebooks/{path.stem}.ipynb)" in front
    positions = [front.index(f"### {caption}") for _, caption in book.PARTS]
    assert positions == sorted(positions)
    assert "(summary.md)" in front and "(ERRATA.md)" in front


def test_book_chapters_show_the_animations_or_say_how_to_make_them(tmp_path, monkeypatch):
    # figures/ is written by make reproduce and not committed: a clone's book cannot link there
    book = _script("book")
    linking = [p for p in NOTEBOOKS if "](../figures/" in p.read_text()]
    assert linking
    for figures in (book.FIGURES, tmp_path):          # the figures present, and none
        monkeypatch.setattr(book, "FIGURES", figures)
        for path in NOTEBOOKS:
            chapter = book.chapter(path)
            assert "](../figures/" not in chapter
            for name in book.linked_figures(path):
                if (figures / name).is_file():
                    assert f"](figures/{name})" in chapter
                else:
                    assert "`make reproduce`" in chapter and f"](figures/{name})" not in chapter
    assert book.missing_figures(NOTEBOOKS) == [p.name[:2] for p in linking]
