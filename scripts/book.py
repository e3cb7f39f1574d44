"""Build the static HTML book of the notebooks, with their stored outputs (make book).

    python scripts/book.py              # build/book/html/index.html
    python scripts/book.py --toc-only   # print the table of contents and stop
    python scripts/book.py --missing-figures   # notebooks whose linked GIFs figures/ lacks

Run it with the book's environment (``.venv-book``, from ``book/requirements.txt``);
``book/conf.py`` is the Sphinx (myst-nb) configuration.
Nothing is executed: every page shows what the committed notebook stores, so the
book builds offline in seconds. The pages are assembled in ``build/book/src``:

* ``book/index.md`` is the front page, for students: the paper, how to read and run
  the chapters, and a list of the chapters by part, written here from the notebooks
  (the README, for developers, stays out of the book);
* every ``notebooks/NN_*.ipynb`` present becomes a chapter, grouped into the
  paper's parts by its number (``PARTS``), so a new or renumbered notebook needs
  no edit here;
* the paper-vs-ours page is gathered from the summary table each notebook
  stores in its outputs (an HTML table with the columns of
  ``paperlib.datasets.SUMMARY_COLUMNS``, whatever the cell that made it): the
  same numbers ``make reproduce`` writes to ``figures/summary.md``, without
  having to run anything first;
* the animations the notebooks link in ``figures/`` (not committed) are copied into
  the book when present; ``make book`` first runs the notebooks that write missing
  ones (``--missing-figures`` names them), and a page whose animation is still missing
  says so;
* ERRATA.md closes the book.

Equations are typeset by the MathJax that the ``sphinx-mathjax-offline`` wheel
ships, copied into the build: no page loads anything from the network.
"""

import argparse
import html
import json
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
BUILD = ROOT / "build" / "book"
SOURCE = BUILD / "src"
HTML = BUILD / "html"
#: Where the notebooks write their figures (as ``paperlib.datasets.figures_dir``).
FIGURES = Path(os.environ.get("PAPERLIB_FIGURES", ROOT / "figures"))
FRONT_PAGE = ROOT / "book" / "index.md"
#: The line of ``book/index.md`` that the list of chapters replaces.
CHAPTERS_MARK = re.compile(r"^<!-- chapters\b.*-->$", flags=re.M)
#: The columns of a notebook's paper-vs-ours table (``paperlib.datasets.SUMMARY_COLUMNS``).
SUMMARY_COLUMNS = ["quantity", "paper", "ours", "unit", "note"]

#: The parts of the book: (first and last notebook number, caption).
PARTS = [
    ((1, 6), "Modelling and identification (paper sections 2-3)"),
    ((7, 8), "Dead time and prediction (paper sections 4-5)"),
    ((9, 10), "Control (paper section 6)"),
    ((11, 99), "Beyond the paper"),
]

def notebooks():
    """The numbered notebooks present, in order."""
    return sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def part_of(path):
    """The caption of the part a notebook belongs to, from its number."""
    number = int(path.name[:2])
    for (first, last), caption in PARTS:
        if first <= number <= last:
            return caption
    raise ValueError(f"{path.name}: number {number} is in no part of PARTS; add one there")


def table_of_contents(paths):
    """The ``_toc.yml`` (sphinx-external-toc's format, a dict): front page, one part a section."""
    parts = {}
    for path in paths:
        parts.setdefault(part_of(path), []).append({"file": f"notebooks/{path.stem}"})
    order = [caption for _, caption in PARTS if caption in parts]
    return {"format": "jb-book", "root": "index",
            "parts": [{"caption": c, "chapters": parts[c]} for c in order]
            + [{"caption": "Results", "chapters": [{"file": "summary"}, {"file": "ERRATA"}]}]}


def _source(cell):
    return "".join(cell["source"])


class _Tables(HTMLParser):
    """The tables of an HTML output: per table, its rows as lists of (tag, text) cells."""

    def __init__(self):
        super().__init__()
        self.tables, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr" and self.tables:
            self.tables[-1].append([])
        elif tag in ("td", "th") and self.tables and self.tables[-1]:
            self._cell = [tag, ""]

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append((self._cell[0], self._cell[1].strip()))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data


def _summary_rows(table):
    """The rows of a parsed table as dicts, if it is a paper-vs-ours table, else None.

    A pandas table may carry its row numbers: a header cell left empty and a ``th``
    opening every body row; both are dropped.
    """
    if not table:
        return None
    header = [text for _, text in table[0]]
    offset = 1 if header[:1] == [""] else 0
    if header[offset:] != SUMMARY_COLUMNS:
        return None
    rows = []
    for row in table[1:]:
        cells = [text for tag, text in row]
        if offset and row and row[0][0] == "th":
            cells = cells[1:]
        if len(cells) == len(SUMMARY_COLUMNS):
            rows.append(dict(zip(SUMMARY_COLUMNS, cells, strict=True)))
    return rows


def _blank(value):
    """A cell as the book shows it: no value is an empty cell, never NaN or None."""
    return "" if value is None or str(value).strip() in ("NaN", "nan", "None", "<NA>") else value


def _recorded(path):
    """The rows ``figures/summary/<notebook>.json`` holds (written when it runs), or None."""
    record = FIGURES / "summary" / f"{path.stem}.json"
    try:
        return json.loads(record.read_text())
    except (OSError, ValueError):
        return None


def _fill_cut_cells(path, rows):
    """Whole text for the cells pandas cut to 50 characters ("..."), where it can be had.

    A notebook stored before its Summary table displayed in full cuts long notes. When
    the record the notebook wrote on its last run agrees with the stored table row by
    row, a cut cell is replaced by the recorded text it starts with; otherwise it stays cut.
    """
    if not any(v.endswith("...") for row in rows for v in row.values()):
        return rows
    record = _recorded(path)
    if not record or len(record) != len(rows):
        return rows
    filled = []
    for row, full in zip(rows, record, strict=True):
        row = dict(row)
        for column, value in row.items():
            whole = "" if full.get(column) is None else str(full.get(column))
            cut = value[:-3]
            if value.endswith("...") and whole.startswith(cut) and len(whole) > len(cut):
                row[column] = whole
        filled.append(row)
    return filled


def stored_summary(path):
    """The rows of the paper-vs-ours table a notebook stores (list of dicts), or None.

    Found from the outputs, not from the code: the first HTML output holding a table
    whose columns are those of :data:`SUMMARY_COLUMNS` (with or without pandas' row
    numbers), whichever cell made it.
    """
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] != "code":
            continue
        for out in cell.get("outputs", []):
            stored = out.get("data", {}).get("text/html")
            if not stored:
                continue
            parser = _Tables()
            parser.feed("".join(stored))
            for table in parser.tables:
                rows = _summary_rows(table)
                if rows is not None:
                    rows = [{c: _blank(v) for c, v in row.items()} for row in rows]
                    return _fill_cut_cells(path, rows)
    return None


def summary_table(rows):
    """A clean HTML table of paper-vs-ours rows: no row numbers, empty cells, whole notes."""
    head = "".join(f"<th>{c}</th>" for c in SUMMARY_COLUMNS)
    body = "\n".join("<tr>" + "".join(f'<td class="summary-{c}">{html.escape(str(r[c]))}</td>'
                                      for c in SUMMARY_COLUMNS) + "</tr>" for r in rows)
    return (f'<table class="summary-table">\n<thead><tr>{head}</tr></thead>\n'
            f"<tbody>\n{body}\n</tbody>\n</table>")


def title_of(path):
    """The first heading of a notebook."""
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] == "markdown":
            match = re.search(r"^#\s+(.+)$", _source(cell), flags=re.M)
            if match:
                return match.group(1).strip()
    return path.stem


def summary_page(paths):
    """The paper-vs-ours page, gathered from the tables the notebooks store."""
    lines = ["# Paper vs this repository", "",
             "Each notebook ends by putting the numbers the paper reports beside the ones it "
             "computes. This page gathers those tables as the committed notebooks store them "
             "(the same numbers `make reproduce` writes to `figures/summary.md`).", ""]
    for path in paths:
        rows = stored_summary(path)
        lines += [f"## {title_of(path)}", "", f"From [{path.stem}](notebooks/{path.stem}.ipynb).",
                  ""]
        if rows is None:
            lines += ["This notebook stores no summary table.", ""]
        else:
            lines += ["```{raw} html", summary_table(rows), "```", ""]
    return "\n".join(lines)


def _yaml(data):
    """YAML for ``_toc.yml``: JSON is YAML, and needs no YAML writer."""
    return json.dumps(data, indent=1) + "\n"


#: A markdown link to a file of the git-ignored figures/ folder (the notebooks link their GIFs).
FIGURES_LINK = re.compile(r"\[([^\]]*)\]\(\.\./figures/([^)\s]+)\)")


def linked_figures(path):
    """The files of figures/ a notebook's text links (its animations), in order."""
    found = []
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] == "markdown":
            found += [m.group(2) for m in FIGURES_LINK.finditer(_source(cell))
                      if m.group(2) not in found]
    return found


def missing_figures(paths):
    """The notebooks (their two-digit numbers) whose linked figures are not in figures/."""
    return [p.name[:2] for p in paths if any(not (FIGURES / f).is_file()
                                             for f in linked_figures(p))]


def _show_figures(text):
    """A markdown cell's text with its links into figures/ shown in the book.

    A linked file that figures/ holds is named in the text and shown below the
    paragraph that links it (``assemble`` copies it beside the chapter); a missing one
    is named with a plain word on how to get it.
    """
    paragraphs = re.split(r"(\n\s*\n)", text)
    for i in range(0, len(paragraphs), 2):
        shown = []

        def name(match, shown=shown):
            file = match.group(2)
            if (FIGURES / file).is_file():
                shown.append(file)
                return f"`{file}`"
            return (f"`figures/{file}` (not in this book: the animation is written when the "
                    f"notebook runs, by `make reproduce`; then `make book` shows it here)")

        paragraphs[i] = FIGURES_LINK.sub(name, paragraphs[i])
        for file in shown:
            paragraphs[i] += f"\n\n![Animation {file}](figures/{file})"
    return "".join(paragraphs)


def chapter(path):
    """A notebook as the book shows it: its links into figures/ become the pictures.

    ``figures/`` is written by ``make reproduce`` and not committed, so the book
    cannot link there: it carries a copy of each linked file that figures/ holds and
    says plainly which ones are missing.
    """
    nb = json.loads(path.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "markdown":
            cell["source"] = _show_figures(_source(cell)).splitlines(keepends=True)
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def _heading(path):
    """The first heading of a markdown file."""
    match = re.search(r"^#\s+(.+)$", path.read_text(), flags=re.M)
    return match.group(1).strip() if match else path.stem


def chapters_list(paths):
    """The front page's list of chapters: per part of ``PARTS``, a link to each chapter."""
    parts = {}
    for path in paths:
        parts.setdefault(part_of(path), []).append(
            f"- [{title_of(path)}](notebooks/{path.stem}.ipynb)")
    lines = []
    for _, caption in PARTS:
        if caption in parts:
            lines += [f"### {caption}", "", *parts[caption], ""]
    lines += ["### Results", "",
              "- [Paper vs this repository](summary.md): every chapter's summary table",
              f"- [{_heading(ROOT / 'ERRATA.md')}](ERRATA.md)", ""]
    return "\n".join(lines)


def front_page(paths):
    """``book/index.md`` with the list of chapters where its mark stands."""
    text = FRONT_PAGE.read_text()
    if not CHAPTERS_MARK.search(text):
        raise SystemExit(f"{FRONT_PAGE}: no '<!-- chapters -->' line for the list of chapters")
    return CHAPTERS_MARK.sub(lambda _: chapters_list(paths).rstrip("\n"), text)


def assemble(paths):
    """Lay out ``build/book/src``: front page, chapters, summary, errata, table of contents."""
    shutil.rmtree(SOURCE, ignore_errors=True)
    (SOURCE / "notebooks" / "figures").mkdir(parents=True)
    (SOURCE / "index.md").write_text(front_page(paths))
    shutil.copy(ROOT / "ERRATA.md", SOURCE / "ERRATA.md")
    for path in paths:
        (SOURCE / "notebooks" / path.name).write_text(chapter(path))
        for file in linked_figures(path):
            if (FIGURES / file).is_file():
                shutil.copy(FIGURES / file, SOURCE / "notebooks" / "figures" / file)
    (SOURCE / "summary.md").write_text(summary_page(paths))
    (SOURCE / "_toc.yml").write_text(_yaml(table_of_contents(paths)))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--toc-only", action="store_true", help="print the _toc.yml and stop")
    parser.add_argument("--missing-figures", action="store_true",
                        help="print the numbers of the notebooks whose linked figures (GIFs) "
                             "figures/ lacks, and stop")
    args = parser.parse_args(argv)
    paths = notebooks()
    if not paths:
        raise SystemExit(f"no NN_*.ipynb notebook in {NOTEBOOKS}")
    if args.missing_figures:
        print(*missing_figures(paths), sep="\n")
        return
    if args.toc_only:
        print(_yaml(table_of_contents(paths)), end="")
        return
    assemble(paths)
    sphinx = Path(sys.executable).parent / "sphinx-build"
    shutil.rmtree(HTML, ignore_errors=True)
    subprocess.run([str(sphinx), "-b", "html", "-c", str(ROOT / "book"), "-W", "--keep-going",
                    "-q", "-d", str(BUILD / "doctrees"), str(SOURCE), str(HTML)], check=True)
    print(f"book: {len(paths)} notebooks -> {(HTML / 'index.html').relative_to(ROOT)}")


if __name__ == "__main__":
    main()
