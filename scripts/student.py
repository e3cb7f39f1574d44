"""Copies of the notebooks for handing out: the exercises without their answers (make student).

    python scripts/student.py               # student/NN_*.ipynb
    python scripts/student.py --out DIR

Every numbered notebook present is copied. From its exercises section (the
markdown cell headed "Exercises" and everything after it) the folded answers,
``<details>...</details>``, are removed and every code cell is emptied,
except the last cell when it only prints the versions. A ``<details>`` fold
whose summary says "Answer" is removed wherever it stands. Everything else,
including the stored outputs of the lessons, is kept. Uses only the standard
library, so it runs without the project's environment.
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


def _source(cell):
    source = cell["source"]
    return source if isinstance(source, str) else "".join(source)


def _lines(text):
    return text.splitlines(keepends=True)


def _is_versions_cell(cell):
    return cell["cell_type"] == "code" and "pl.versions()" in _source(cell)


def without_answers(nb):
    """A copy of a notebook (as read by ``json``) with its exercises' answers removed."""
    nb = copy.deepcopy(nb)
    cells = nb["cells"]
    start = next((i for i, c in enumerate(cells)
                  if c["cell_type"] == "markdown" and EXERCISES.search(_source(c))), len(cells))
    for i, cell in enumerate(cells):
        in_exercises = i >= start
        if cell["cell_type"] == "markdown":
            text = (DETAILS if in_exercises else ANSWER).sub("", _source(cell))
            cell["source"] = _lines(re.sub(r"\n{3,}", "\n\n", text).rstrip("\n"))
        elif cell["cell_type"] == "code" and in_exercises and not (
                i == len(cells) - 1 and _is_versions_cell(cell)):
            cell["source"] = []
            cell["outputs"] = []
            cell["execution_count"] = None
    nb["metadata"].pop("widgets", None)
    return nb


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="folder to write to")
    args = parser.parse_args(argv)
    paths = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
    if not paths:
        raise SystemExit(f"no NN_*.ipynb notebook in {NOTEBOOKS}")
    args.out.mkdir(parents=True, exist_ok=True)
    for old in args.out.glob("[0-9][0-9]_*.ipynb"):   # a renamed notebook leaves no stale copy
        old.unlink()
    for path in paths:
        nb = without_answers(json.loads(path.read_text(encoding="utf-8")))
        text = json.dumps(nb, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
        (args.out / path.name).write_text(text, encoding="utf-8")
    shown = args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out
    print(f"{len(paths)} notebooks without their answers in {shown}/")


if __name__ == "__main__":
    main()
