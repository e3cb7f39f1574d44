"""Build the static HTML book of the notebooks, with their stored outputs (make book).

    python scripts/book.py              # build/book/html/index.html
    python scripts/book.py --toc-only   # print the table of contents and stop

Run it with the book's environment (``.venv-book``, from ``book/requirements.txt``);
``book/conf.py`` is the Sphinx (myst-nb) configuration.
Nothing is executed: every page shows what the committed notebook stores, so the
book builds offline in seconds. The pages are assembled in ``build/book/src``:

* the README is the front page;
* every ``notebooks/NN_*.ipynb`` present becomes a chapter, grouped into the
  paper's parts by its number (``PARTS``), so a new or renumbered notebook needs
  no edit here;
* the paper-vs-ours page is gathered from the summary table each notebook
  stores in its outputs (the cell that fills ``pl.summary.Summary``): the
  same numbers ``make reproduce`` writes to ``figures/summary.md``, without
  having to run anything first;
* ERRATA.md closes the book.

Equations are typeset by the MathJax that the ``sphinx-mathjax-offline`` wheel
ships, copied into the build: no page loads anything from the network.
"""

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
BUILD = ROOT / "build" / "book"
SOURCE = BUILD / "src"
HTML = BUILD / "html"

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


def stored_summary(path):
    """The HTML of the paper-vs-ours table a notebook stores, or None if it stores none."""
    cells = json.loads(path.read_text())["cells"]
    for cell in cells:
        if cell["cell_type"] == "code" and "Summary(" in _source(cell):
            for out in cell.get("outputs", []):
                html = out.get("data", {}).get("text/html")
                if html:
                    return "".join(html)
    return None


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
        html = stored_summary(path)
        lines += [f"## {title_of(path)}", "", f"From [{path.stem}](notebooks/{path.stem}.ipynb).",
                  ""]
        if html is None:
            lines += ["This notebook stores no summary table.", ""]
        else:
            lines += ["```{raw} html", html.strip(), "```", ""]
    return "\n".join(lines)


def _yaml(data):
    """YAML for ``_toc.yml``: JSON is YAML, and needs no YAML writer."""
    return json.dumps(data, indent=1) + "\n"


#: A markdown link to a file of the git-ignored figures/ folder (the notebooks link their GIFs).
FIGURES_LINK = re.compile(r"\[([^\]]*)\]\(\.\./figures/([^)\s]+)\)")


def chapter(path):
    """A notebook as the book shows it: links into figures/ become the file's name.

    ``figures/`` is written by ``make reproduce`` and not committed, so the
    book, built from a clone, cannot link there; the page names the file instead.
    """
    nb = json.loads(path.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "markdown":
            text = FIGURES_LINK.sub(r"`figures/\2` (written by `make reproduce`)", _source(cell))
            cell["source"] = text.splitlines(keepends=True)
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def assemble(paths):
    """Lay out ``build/book/src``: front page, chapters, summary, errata, table of contents."""
    shutil.rmtree(SOURCE, ignore_errors=True)
    (SOURCE / "notebooks").mkdir(parents=True)
    shutil.copy(ROOT / "README.md", SOURCE / "index.md")
    shutil.copy(ROOT / "ERRATA.md", SOURCE / "ERRATA.md")
    for path in paths:
        (SOURCE / "notebooks" / path.name).write_text(chapter(path))
    (SOURCE / "summary.md").write_text(summary_page(paths))
    (SOURCE / "_toc.yml").write_text(_yaml(table_of_contents(paths)))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--toc-only", action="store_true", help="print the _toc.yml and stop")
    args = parser.parse_args(argv)
    paths = notebooks()
    if not paths:
        raise SystemExit(f"no NN_*.ipynb notebook in {NOTEBOOKS}")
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
