"""The rendered book, as a student reads it: offline, every image loads, equations are typeset."""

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


def test_front_page_is_the_readme_with_the_table_of_contents(page):
    _load(page, HTML / "index.html")
    assert "Visually observed robots" in page.locator("h1").first.inner_text()
    toc = page.locator("nav.bd-links").inner_text()
    for caption in ("Modelling and identification", "Beyond the paper", "Results"):
        assert caption in toc
    notebooks = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    links = page.evaluate("() => [...document.querySelectorAll('nav.bd-links a')]"
                          ".map(a => a.getAttribute('href'))")
    for stem in notebooks:
        assert any(f"notebooks/{stem}.html" in href for href in links), stem
    assert any("summary.html" in href for href in links)
    _assert_offline_and_clean(page)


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
