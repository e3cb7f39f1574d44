"""JupyterLab, as a teacher uses it: notebooks open unmodified, the what-if panel works.

Both tests share one JupyterLab page (``lab_page``): the first opens every notebook from
the file browser and saves them all, the second runs the what-if notebook already open.
"""

import difflib
import json
import platform
import time

import pytest

pytestmark = pytest.mark.timeout(300)

WHAT_IF = "11_what_if.ipynb"
PANEL_CELL = ".jp-CodeCell:has(.jp-InputArea:has-text('figures.interactive_panel'))"


@pytest.fixture(scope="module")
def lab_page(lab, browser):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.errors = errors
    page.goto(lab.url("lab?reset"))
    page.wait_for_selector(".jp-DirListing-item", timeout=90_000)
    try:
        yield page
    finally:
        context.close()


def _tab(page, name):
    return page.locator(".lm-DockPanel-tabBar .lm-TabBar-tab", has_text=name)


def _menu(page, menu, item):
    page.get_by_role("menuitem", name=menu, exact=True).click()
    page.get_by_role("menuitem", name=item, exact=True).click()


def _saved(path, stamp, timeout=60):
    """The file's bytes once JupyterLab has written it anew (complete JSON, no longer moving)."""
    deadline, last = time.monotonic() + timeout, None
    while time.monotonic() < deadline:
        time.sleep(0.3)
        if path.stat().st_mtime_ns == stamp:
            continue
        data = path.read_bytes()
        try:
            json.loads(data)
        except ValueError:
            continue                                    # still being written
        if data == last:
            return data
        last = data
    raise AssertionError(f"JupyterLab did not save {path.name} within {timeout} s")


def _as_saved_by(data, python_version):
    """The bytes JupyterLab should write back: the same, unless the kernel's Python differs.

    A notebook stores the version of the Python that executed it (``language_info``); a
    kernel of another version (``make PYTHON=python3.13``) rewrites that one field, and
    nothing else.
    """
    nb = json.loads(data)
    if nb["metadata"]["language_info"]["version"] == python_version:
        return data, False
    nb["metadata"]["language_info"]["version"] = python_version
    return (json.dumps(nb, indent=1, sort_keys=True, ensure_ascii=False) + "\n").encode(), True


def test_open_and_save_leaves_every_notebook_unchanged(lab, lab_page):
    page = lab_page
    paths = sorted(lab.root.glob("[0-9][0-9]_*.ipynb"))
    assert paths
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in paths}
    for path in paths:
        page.locator(".jp-DirListing-item", has_text=path.name).dblclick()
        _tab(page, path.name).wait_for(timeout=60_000)
    for path in paths:                 # every kernel up; the frontend has its language_info
        lab.kernel_idle(path.name)
    page.wait_for_timeout(2000)
    expected = {p: _as_saved_by(before[p][0], platform.python_version()) for p in paths}
    dirty = [p.name for p in paths if "jp-mod-dirty" in _tab(page, p.name).get_attribute("class")
             and not expected[p][1]]
    assert not dirty, f"marked modified on opening, before any change: {dirty}"

    _menu(page, "File", "Save All")
    for path in paths:
        data, stamp = before[path]
        after = _saved(path, stamp)
        want = expected[path][0]
        diff = "".join(difflib.unified_diff(want.decode().splitlines(True),
                                            after.decode().splitlines(True), n=1))
        assert after == want, f"saving {path.name} unchanged rewrote it:\n{diff[:3000]}"


def _figure_src(cell):
    img = cell.locator(".widget-output img")
    return img.first.get_attribute("src") if img.count() else None


def test_what_if_panel_shows_a_picture_then_works_when_run(lab, lab_page):
    page = lab_page
    if not _tab(page, WHAT_IF).count():
        page.locator(".jp-DirListing-item", has_text=WHAT_IF).dblclick()
    _tab(page, WHAT_IF).click()
    lab.kernel_idle(WHAT_IF)
    cell = page.locator(PANEL_CELL)
    assert cell.count() == 1
    # Not run yet: the stored picture, not the widget's text repr.
    picture = cell.locator(".jp-OutputArea-output img")
    assert picture.count() == 1
    assert picture.evaluate("img => img.complete && img.naturalWidth > 300")
    assert "VBox(children" not in cell.inner_text()

    _menu(page, "Run", "Run All Cells")
    sliders = cell.locator(".widget-slider")
    sliders.nth(5).wait_for(timeout=180_000)
    assert sliders.count() == 6
    assert cell.locator(".widget-checkbox input[type=checkbox]").count() == 1
    cell.locator(".widget-output img").first.wait_for(timeout=60_000)
    first = _figure_src(cell)

    readout = sliders.filter(has_text="plant delay D").locator(".widget-readout")
    assert readout.inner_text().strip() == "8"
    readout.click()
    page.keyboard.press("Control+a")
    page.keyboard.type("12")
    page.keyboard.press("Enter")
    deadline = time.monotonic() + 60
    while _figure_src(cell) in (None, first) and time.monotonic() < deadline:
        time.sleep(0.3)
    assert _figure_src(cell) not in (None, first), "moving the delay slider redrew nothing"
    assert readout.inner_text().strip() == "12"
    assert cell.locator(".widget-output img").first.evaluate(
        "img => img.complete && img.naturalWidth > 300")

    assert "Error displaying widget" not in page.locator(".jp-Notebook").first.inner_text()
    assert "Error displaying widget" not in cell.inner_text()
    widget_errors = [e for e in page.errors if "widget" in e.lower()]
    assert not widget_errors, widget_errors
