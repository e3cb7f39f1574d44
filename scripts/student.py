"""Copies of the notebooks for handing out: the exercises without their answers (make student).

    python scripts/student.py               # student/NN_*.ipynb
    python scripts/student.py --out DIR

Every numbered notebook present is copied. In each copy:

* The exercises section (the markdown cell headed "Exercises" and everything
  after it) loses its folded answers, ``<details>...</details>``, and is split
  into its heading and one markdown cell per numbered exercise, each followed
  by an empty code cell to work in. Any code cell of the section is emptied,
  except the last cell when it only prints the versions. A ``<details>`` fold
  whose summary says "Answer" is removed wherever it stands.
* The stored outputs listed in ``CLEARED`` below are removed: those that would
  give an exercise's answer away. A markdown cell after the notebook's title
  cell says where the exercise cells are and which outputs were cleared, and
  why ("run the cell to see it").

Everything else, including the other stored outputs of the lessons, is kept.
The teacher's notebooks are not changed. Uses only the standard library, so it
runs without the project's environment.
"""

import argparse
import copy
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
OUT = ROOT / "student"

EXERCISES = re.compile(r"^#+\s+Exercises\b", flags=re.M)
DETAILS = re.compile(r"[ \t]*<details>.*?</details>[ \t]*\n?", flags=re.S)
ANSWER = re.compile(r"[ \t]*<details>\s*<summary>\s*(Answer|Solution)\b.*?</details>[ \t]*\n?",
                    flags=re.S | re.I)
ITEM = re.compile(r"^\d+\.\s", flags=re.M)          # a numbered exercise, at the line start
HEADING = re.compile(r"^#+\s+(.+?)\s*$", flags=re.M)

# Stored outputs that would give an exercise's answer away, per notebook (file stem):
# cell id (the nbformat id, stable in these notebooks), which outputs ("all", or "table":
# only the cell's returned value, its execute_result, keeping what it prints and draws),
# what they show and the exercise they would answer. Outputs an exercise names as the
# reference to check a derivation against (the printed limits of 09 and 11 exercise 1,
# the printed offsets of 10 exercise 1) are kept, and so are figures, from which the
# asked-for numbers cannot be read to the digits the exercises ask for.
CLEARED = {
    "04_els_iv_pem": [
        {"cell": "cell-12", "outputs": "text",
         "replace": ("Nor does a positive margin stop them: the next cell\nfits a first-order "
                     "noise model (exercise 1), every margin is positive, and $x$\nand $y$ "
                     "still wander over several standard errors.",
                     "Does a positive margin stop them? The next cell fits a\nfirst-order "
                     "noise model: what it gives is exercise 1."),
         "what": "a sentence of the lesson that reads the next cell's result",
         "why": "it states exercise 1's answer"},
        {"cell": "cell-12b", "outputs": "all",
         "what": "the convergence margins and the wander of ELS with a first-order noise model",
         "why": "they are the result exercise 1 asks you to predict and then check"},
    ],
    "05_validation_and_structure": [
        {"cell": "60ba645c", "outputs": "text",
         "replace": ("LS is biased on the position lines and its criteria inherit the bias: "
                     "with PEM\n(exercise 1) every line picks $d = 8$.",
                     "LS is biased on the position lines; whether its criteria inherit the "
                     "bias is\nexercise 1."),
         "what": "a sentence of the lesson on the delay PEM picks",
         "why": "it states exercise 1's answer"},
    ],
    "07_dead_time_root_locus": [
        {"cell": "cell-18", "outputs": "all",
         "what": "the table of the exact critical gain for every dead time up to 15 "
                 "(and the rule of thumb's error over it)",
         "why": "exercises 1 and 2 could be read off it"},
    ],
    "08_prediction": [
        {"cell": "cell-15", "outputs": "all",
         "what": "the table of the prediction errors at horizons 1, 5, 7, 10 and 20",
         "why": "exercise 2 could be read off it, and it brackets exercise 1's answer"},
    ],
    "09_pi_delay_compensation": [
        {"cell": "c09-16", "outputs": "all",
         "what": "the settling times on the model and the set-point crossings with a "
                 "perfect camera",
         "why": "the crossings answer exercise 2"},
        {"cell": "c09-16b", "outputs": "text",
         "replace": ("With a perfect camera the\npredictor loop at $g$ = 3 crosses the "
                     "set-point once instead of some five times:\nthere the repeated swings "
                     "are the camera noise, amplified by the predictor and\npassed on by the "
                     "gain. At the larger margins it crosses as often as with the\nnoise: "
                     "there the swings are the gain's.",
                     "What the perfect camera shows is exercise 2."),
         "what": "the lesson's reading of the perfect-camera check",
         "why": "it states exercise 2's answer"},
    ],
    "11_what_if": [
        {"cell": "cd31046a", "outputs": "text",
         "replace": (", and closing it makes both loops\nadmissible (exercise 4); the leak "
                     "alone removes the PI alone from eq. (5), not the\npredictor, which it "
                     "fails together with ELS's other coefficients.",
                     ". Is it the cause? That is\nexercise 4."),
         "what": "a sentence of the lesson on what closing the ELS integrator does",
         "why": "it states exercise 4's answer"},
        {"cell": "cell-06", "outputs": "table",
         "what": "the table of the stability limits for every delay from 1 to 16 (the figure "
                 "and the printed lines stay)",
         "why": "exercise 2 could be read off its column for delay 12 (exercise 1 checks "
                "against it too: run the cell once you have derived the two limits)"},
    ],
    "12_position_control": [
        {"cell": "1f0c88d2", "outputs": "all",
         "what": "the critical dead time and period of the linearised heading loop, the "
                 "unstable radius per dead time and the table of its largest root",
         "why": "they print the result exercise 1 asks you to derive; run the cell to check "
                "your derivation"},
    ],
}


def _source(cell):
    source = cell["source"]
    return source if isinstance(source, str) else "".join(source)


def _lines(text):
    return text.splitlines(keepends=True)


def _is_versions_cell(cell):
    return cell["cell_type"] == "code" and "pl.versions()" in _source(cell)


def _markdown(cell_id, text):
    return {"cell_type": "markdown", "id": cell_id, "metadata": {}, "source": _lines(text)}


def _empty_code(cell_id):
    return {"cell_type": "code", "execution_count": None, "id": cell_id, "metadata": {},
            "outputs": [], "source": []}


def split_exercises(cell):
    """The exercises cell as its heading cell and one cell per numbered exercise,
    each exercise followed by an empty code cell (ids derived from the cell's)."""
    text = _source(cell)
    items = list(ITEM.finditer(text))
    if not items:
        return [cell]
    numbers = [int(m.group(0).split(".")[0]) for m in items]
    if numbers != list(range(1, len(items) + 1)):
        raise SystemExit(f"exercises cell {cell.get('id')!r}: items numbered {numbers}, "
                         "not 1, 2, ...: a line starting with a number and a dot?")
    starts = [m.start() for m in items]
    base = cell.get("id", "exercises")
    head = dict(cell, source=_lines(text[:starts[0]].rstrip("\n")))
    cells = [head]
    for n, (a, b) in enumerate(zip(starts, [*starts[1:], len(text)], strict=True), start=1):
        cells.append(_markdown(f"{base}-ex{n}", text[a:b].rstrip("\n")))
        cells.append(_empty_code(f"{base}-ex{n}-code"))
    return cells


def without_answers(nb):
    """A copy of a notebook (as read by ``json``) with its exercises' answers removed
    and each exercise followed by an empty code cell."""
    nb = copy.deepcopy(nb)
    cells = nb["cells"]
    start = next((i for i, c in enumerate(cells)
                  if c["cell_type"] == "markdown" and EXERCISES.search(_source(c))), len(cells))
    out = []
    for i, cell in enumerate(cells):
        in_exercises = i >= start
        if cell["cell_type"] == "markdown":
            text = (DETAILS if in_exercises else ANSWER).sub("", _source(cell))
            cell["source"] = _lines(re.sub(r"\n{3,}", "\n\n", text).rstrip("\n"))
            if i == start:
                out.extend(split_exercises(cell))
                continue
        elif cell["cell_type"] == "code" and in_exercises and not (
                i == len(cells) - 1 and _is_versions_cell(cell)):
            cell["source"] = []
            cell["outputs"] = []
            cell["execution_count"] = None
        out.append(cell)
    nb["cells"] = out
    nb["metadata"].pop("widgets", None)
    return nb


def _where(cells, index):
    """Where a cell stands, for a reader: its section heading and its first line of code."""
    section = next((m.group(1) for c in reversed(cells[:index]) if c["cell_type"] == "markdown"
                    for m in list(HEADING.finditer(_source(c)))[-1:]), None)
    first = next((line.strip() for line in _source(cells[index]).splitlines()
                  if line.strip() and not line.lstrip().startswith("#")), "")
    if len(first) > 60:
        first = first[:57].rstrip() + "..."
    where = f"the cell starting `{first}`" if first else "a code cell"
    return f"{where} in section *{section}*" if section else where


def clear_outputs(nb, entries, name="notebook"):
    """Remove the listed stored outputs (in place); a list of (entry, where) cleared."""
    cells = nb["cells"]
    index = {c.get("id"): i for i, c in enumerate(cells)}
    done = []
    for entry in entries:
        if entry["cell"] not in index:
            raise SystemExit(f"{name}: no cell with id {entry['cell']!r} (listed in CLEARED "
                             "in scripts/student.py); update the list")
        i = index[entry["cell"]]
        cell = cells[i]
        if entry["outputs"] == "text":           # a lesson sentence that states an answer
            if cell["cell_type"] != "markdown":
                raise SystemExit(f"{name}: cell {entry['cell']!r} listed with 'text' in "
                                 "CLEARED is not markdown")
            old, new = entry["replace"]
            if old not in _source(cell):
                raise SystemExit(f"{name}: the sentence to replace in cell {entry['cell']!r} "
                                 "(CLEARED in scripts/student.py) is gone; update the list")
            cell["source"] = _lines(_source(cell).replace(old, new))
            done.append((entry, _where(cells, i)))
            continue
        if cell["cell_type"] != "code":
            raise SystemExit(f"{name}: cell {entry['cell']!r} listed in CLEARED is not code")
        if entry["outputs"] == "all":
            cell["outputs"] = []
            cell["execution_count"] = None
        elif entry["outputs"] == "table":
            cell["outputs"] = [o for o in cell["outputs"] if o["output_type"] != "execute_result"]
        else:
            raise SystemExit(f"{name}: outputs must be 'all', 'table' or 'text', not "
                             f"{entry['outputs']!r}")
        done.append((entry, _where(cells, i)))
    return done


def student_note(cleared):
    """The markdown of the note the student copy adds after the title cell."""
    text = ("**Student copy.** Every exercise at the end has an empty code cell below it to "
            "work in. Run the notebook from the top first (Run > Run All Cells): the "
            "exercises use what the lessons compute.")
    if not cleared:
        return text + " No stored output of this notebook was cleared."
    text += ("\n\nSome stored outputs are cleared because they would give an exercise's "
             "answer away; run the cell to see it:\n")
    for entry, where in cleared:
        what = entry["what"][0].upper() + entry["what"][1:]
        text += f"\n* {what}: {where}. Cleared because {entry['why']}."
    return text


def student_copy(nb, name):
    """The student copy of one notebook (as read by ``json``), ``name`` its file stem."""
    nb = without_answers(nb)
    cleared = clear_outputs(nb, CLEARED.get(name, []), name)
    cells = nb["cells"]
    first = next(i for i, c in enumerate(cells) if c["cell_type"] == "markdown")
    note = _markdown(f"{cells[first].get('id', 'title')}-student", student_note(cleared))
    cells.insert(first + 1, note)
    return nb


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="folder to write to")
    args = parser.parse_args(argv)
    paths = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
    if not paths:
        raise SystemExit(f"no NN_*.ipynb notebook in {NOTEBOOKS}")
    unknown = set(CLEARED) - {p.stem for p in paths}
    if unknown:
        raise SystemExit(f"CLEARED in scripts/student.py names no notebook: {sorted(unknown)}")
    args.out.mkdir(parents=True, exist_ok=True)
    for old in args.out.glob("[0-9][0-9]_*.ipynb"):   # a renamed notebook leaves no stale copy
        old.unlink()
    for path in paths:
        nb = student_copy(json.loads(path.read_text(encoding="utf-8")), path.stem)
        text = json.dumps(nb, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
        (args.out / path.name).write_text(text, encoding="utf-8")
    out = args.out.resolve()
    shown = out.relative_to(ROOT) if out.is_relative_to(ROOT) else out
    cleared = sum(len(v) for v in CLEARED.values())
    print(f"{len(paths)} notebooks without their answers in {shown}/ ({cleared} stored "
          f"outputs cleared); open them with  make lab LAB_DIR={shown}")


if __name__ == "__main__":
    main()
