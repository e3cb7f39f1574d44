"""The rendered book, as a student reads it: offline, every image loads, equations are typeset."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = ROOT / "build" / "book" / "html"
LOCAL = ("file:", "data:", "blob:", "about:")

pytestmark = pytest.mark.timeout(120)


def _load(page, path):
    assert path.exists(), f"{path} is missing: build the book first (make book)"
    page.goto(path.as_uri(), wait_until="load")
    page.evaluate("""() => Promise.all([...document.images].map(img => img.complete ? null
        : new Promise(done => { img.onload = img.onerror = done; })))""")
    broken = page.evaluate(
        "() => [...document.images].filter(i => !i.naturalWidth).map(i => i.src)")
    assert not broken, f"images that did not load: {broken}"
    return page.evaluate("() => document.images.length")


def _assert_offline_and_clean(page):
    remote = [u for u in page.log.requests if not u.startswith(LOCAL)]
    assert not remote, f"the page fetched from the network: {remote}"
    assert not page.log.errors, f"console errors: {page.log.errors}"


def _notebooks():
    return sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def _pages():
    """Every page of the book: front page, chapters, summary, errata."""
    return [HTML / "index.html", *(HTML / "notebooks" / f"{p.stem}.html" for p in _notebooks()),
            HTML / "summary.html", HTML / "ERRATA.html"]


def test_front_page_is_for_students_and_links_every_chapter(page):
    _load(page, HTML / "index.html")
    assert "Visually observed robots" in page.locator("h1").first.inner_text()
    toc = page.locator("nav.bd-links").inner_text()
    for caption in ("Modelling and identification", "Beyond the paper", "Results"):
        assert caption in toc
    main = page.locator("main")
    text = main.inner_text()
    # the paper, by title and authors; how to run the chapters; not the developers' README
    assert "Improved control of visually observed robotic agents" in text
    assert "Pereira" in text and "Aguirre" in text
    assert "make lab" in text and "make student" in text and "LAB_DIR=student" in text
    for developer_word in ("ruff", "chromium", "environment.txt", "nbval"):
        assert developer_word not in text, developer_word
    # the chapters, linked from the page itself (not only the side bar), by part and title
    links = main.evaluate("m => [...m.querySelectorAll('a')].map(a => [a.getAttribute('href'),"
                          " a.innerText])")
    for path in _notebooks():
        linked = [name for href, name in links if href.endswith(f"notebooks/{path.stem}.html")]
        assert linked and linked[0].startswith(path.name[:2]), path.stem
    assert any(href.endswith("summary.html") for href, _ in links)
    for href in page.evaluate("() => [...document.querySelectorAll('nav.bd-links a')]"
                              ".map(a => a.getAttribute('href'))"):
        assert "README" not in href
    _assert_offline_and_clean(page)


def test_code_and_output_never_scroll_sideways_at_a_laptop_width(browser):
    """At a 1280 px window no code or output block, table or page is wider than its box."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    try:
        for path in _pages():
            page.goto(path.as_uri(), wait_until="load")
            wide = page.evaluate("""() => {
                const blocks = [...document.querySelectorAll(
                    'main pre, main div.highlight, main table, .cell_input, .cell_output,'
                    + ' .cell_output .output, .cell_output div')];
                const wide = blocks.filter(e => e.scrollWidth > e.clientWidth)
                    .map(e => `${e.tagName}.${e.className} ${e.scrollWidth} > ${e.clientWidth}: `
                              + (e.innerText || '').slice(0, 60));
                const root = document.documentElement;
                if (root.scrollWidth > root.clientWidth) wide.push(`page ${root.scrollWidth}`);
                return wide;
            }""")
            assert not wide, f"{path.name}: scrolls sideways: {wide[:5]}"
        # the longest code line of the notebooks fits: the column holds 88 characters
        page.goto((HTML / "notebooks" / f"{_notebooks()[0].stem}.html").as_uri())
        fits = page.evaluate("""() => {
            const pre = document.querySelector('.cell_input pre');
            const probe = document.createElement('span');
            probe.textContent = 'x'.repeat(88);
            pre.appendChild(probe);
            const style = getComputedStyle(pre);
            const room = pre.clientWidth - parseFloat(style.paddingLeft)
                         - parseFloat(style.paddingRight);
            const width = probe.getBoundingClientRect().width;
            probe.remove();
            return [width, room];
        }""")
        assert fits[0] <= fits[1], f"88 characters take {fits[0]} px of {fits[1]}"
    finally:
        context.close()


def test_paper_vs_ours_page_holds_every_notebooks_table_cleanly(page):
    _load(page, HTML / "summary.html")
    main = page.locator("main")
    tables = main.locator("table")
    assert tables.count() == len(_notebooks())               # every notebook stores one
    headers = tables.first.locator("th").all_inner_texts()
    assert [h.strip() for h in headers] == ["quantity", "paper", "ours", "unit", "note"]
    cells = main.locator("td").all_inner_texts()
    assert not [c for c in cells if c.strip() in ("NaN", "None", "nan")]
    assert not main.locator("tbody th").count()               # no row numbers
    _assert_offline_and_clean(page)


def test_every_linked_animation_appears_in_the_book(page):
    link = re.compile(r"\]\(\.\./figures/([^)\s]+\.gif)\)")
    found = 0
    for path in _notebooks():
        gifs = link.findall(path.read_text())
        if not gifs:
            continue
        _load(page, HTML / "notebooks" / f"{path.stem}.html")      # every image loads
        shown = page.evaluate("() => [...document.images].map(i => i.src.split('/').pop())")
        for gif in gifs:
            assert gif in shown, f"{path.stem}: {gif} is not shown"
            found += 1
        _assert_offline_and_clean(page)
    assert found >= 1


def test_no_page_shows_a_stray_file_name_under_a_figure(page):
    for path in _pages():
        page.goto(path.as_uri(), wait_until="load")
        outputs = " ".join(page.locator(".cell_output").all_inner_texts())
        assert not re.search(r"'[^'\s]+\.(png|gif)'", outputs), path.name


def test_notebook_page_typesets_equations_and_shows_its_figures(page):
    images = _load(page, HTML / "notebooks" / "07_dead_time_root_locus.html")
    assert images >= 3
    page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise",
                           timeout=30_000)
    page.evaluate("() => MathJax.startup.promise")
    maths = page.locator(".math").count()
    typeset = page.locator(".math mjx-container").count()
    assert maths > 10 and typeset == maths
    text = page.locator("main").inner_text()
    assert "\\(" not in text and "\\[" not in text and "$K" not in text
    _assert_offline_and_clean(page)


def test_what_if_page_shows_the_panel_picture(page):
    _load(page, HTML / "notebooks" / "11_what_if.html")
    panel = page.locator("div.cell:has(.cell_input:has-text('interactive_panel')) .cell_output")
    assert panel.count() == 1
    assert panel.locator("img").count() == 1                  # the picture, loaded (see _load)
    assert "VBox(children" not in page.locator("main").inner_text()
    _assert_offline_and_clean(page)
