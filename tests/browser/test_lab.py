"""JupyterLab, as a teacher uses it: notebooks open unmodified, the what-if panel works.

Both tests share one JupyterLab page (``lab_page``): the first opens every notebook from
the file browser and saves them all, the second runs the what-if notebook already open.
"""

import difflib
import json
import platform
import statistics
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
    img = cell.locator(".widget-image")
    return img.first.get_attribute("src") if img.count() else None


def _autosaved(lab, page, name, timeout=90):
    """The notebook's bytes once every cell has run and autosave has written it."""
    deadline = time.monotonic() + timeout
    panel = page.locator(".jp-NotebookPanel:not(.lm-mod-hidden)")
    while time.monotonic() < deadline:                 # no cell queued or running: [*]
        if not panel.locator(".jp-InputPrompt", has_text="*").count():
            break
        time.sleep(0.3)
    lab.kernel_idle(name)
    tab = _tab(page, name)
    while "jp-mod-dirty" in (tab.get_attribute("class") or ""):
        assert time.monotonic() < deadline, f"autosave did not write {name} in {timeout} s"
        time.sleep(0.3)
    return _saved(lab.root / name, None, timeout=10)


def _expected(path):
    return _as_saved_by(path.read_bytes(), platform.python_version())[0]


# The browser's clock, at the release of the mouse and at the load of the panel's next
# figure: a redraw's time, as the user sees it.
_WATCH_REDRAW = """cell => {
  const img = cell.querySelector('.widget-image');
  window._paperlib = {up: null, loaded: null};
  document.addEventListener('mouseup', () => {
    window._paperlib.up = performance.now(); window._paperlib.loaded = null;
  }, true);
  img.addEventListener('load', () => { window._paperlib.loaded = performance.now(); });
}"""


def _drag_delay_to(page, cell, value):
    """Drag the plant-delay slider's handle to ``value``; the redraw time [s]."""
    slider = cell.locator(".widget-slider").filter(has_text="plant delay D")
    track, handle = slider.locator(".noUi-base"), slider.locator(".noUi-handle")
    low, high = (float(handle.get_attribute(f"aria-value{e}")) for e in ("min", "max"))
    box, grip = track.bounding_box(), handle.bounding_box()
    y = grip["y"] + grip["height"] / 2
    page.mouse.move(grip["x"] + grip["width"] / 2, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * (value - low) / (high - low), y, steps=8)
    page.mouse.up()
    page.wait_for_function("() => window._paperlib.loaded !== null", timeout=30_000)
    seconds = page.evaluate("() => (window._paperlib.loaded - window._paperlib.up) / 1000")
    assert slider.locator(".widget-readout").inner_text().strip() == str(value)
    return seconds


def test_what_if_panel_shows_a_picture_then_works_when_run(lab, lab_page, pytestconfig):
    page = lab_page
    path = lab.root / WHAT_IF
    expected = _expected(path)
    if not _tab(page, WHAT_IF).count():
        page.locator(".jp-DirListing-item", has_text=WHAT_IF).dblclick()
    _tab(page, WHAT_IF).click()
    lab.kernel_idle(WHAT_IF)
    cell = page.locator(PANEL_CELL)
    assert cell.count() == 1
    # Not run yet: the stored picture, not the widget's text repr.
    picture = cell.locator(".jp-OutputArea-output img")
    try:
        picture.first.wait_for(timeout=30_000)
    except Exception:                                # say what the cell shows instead
        raise AssertionError(f"no stored picture in the panel cell; it shows: "
                             f"{cell.locator('.jp-OutputArea').inner_html()[:1500]}") from None
    assert picture.count() == 1
    assert picture.evaluate("img => img.complete && img.naturalWidth > 300")
    assert "VBox(children" not in cell.inner_text()

    _menu(page, "Run", "Run All Cells")
    sliders = cell.locator(".widget-slider")
    sliders.nth(5).wait_for(timeout=180_000)
    assert sliders.count() == 6
    assert cell.locator(".widget-checkbox input[type=checkbox]").count() == 1
    cell.locator(".widget-image").first.wait_for(timeout=60_000)

    # Run All left the notebook as committed: autosave writes the same bytes.
    after = _autosaved(lab, page, WHAT_IF)
    diff = "".join(difflib.unified_diff(expected.decode().splitlines(True),
                                        after.decode().splitlines(True), n=1))
    assert after == expected, f"Run All and autosave changed {WHAT_IF}:\n{diff[:3000]}"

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
    assert _figure_src(cell) not in (None, first), "typing a delay redrew nothing"
    assert readout.inner_text().strip() == "12"
    assert cell.locator(".widget-image").first.evaluate(
        "img => img.complete && img.naturalWidth > 300")

    # Five drags of the delay slider, each to a new value (nothing cached), sample exact.
    cell.evaluate(_WATCH_REDRAW)
    times = [_drag_delay_to(page, cell, v) for v in (10, 13, 11, 15, 9)]
    line = (f"what-if panel, redraw after a slider release: median "
            f"{statistics.median(times):.3f} s (moves: "
            + ", ".join(f"{t:.3f}" for t in times) + ")")
    print(f"\n{line}")
    # printed again after the run, by conftest.pytest_terminal_summary
    pytestconfig.paperlib_measured = [*getattr(pytestconfig, "paperlib_measured", []), line]

    assert "Error displaying widget" not in page.locator(".jp-Notebook").first.inner_text()
    assert "Error displaying widget" not in cell.inner_text()
    widget_errors = [e for e in page.errors if "widget" in e.lower()]
    assert not widget_errors, widget_errors
    # Moving sliders changes no output: the file is still the committed one.
    page.wait_for_timeout(lab.autosave_s * 2000)
    assert path.read_bytes() == expected


def test_a_progress_bar_leaves_the_notebook_clean(lab, lab_page):
    """A cell showing paperlib's progress bar: the bar goes, the saved file is unchanged."""
    import nbformat

    page = lab_page
    stored = nbformat.read(lab.root / WHAT_IF, as_version=4)
    nb = nbformat.v4.new_notebook(metadata=stored.metadata)
    nb.cells = [
        nbformat.v4.new_code_cell("import time\n\nfrom paperlib.batches import progress",
                                  id="imports", execution_count=1),
        nbformat.v4.new_code_cell(
            "with progress(20, \"steps\", show=True) as bar:  # forced on, as long work\n"
            "    for _ in range(20):\n        time.sleep(0.15)\n        bar.update()",
            id="bar", execution_count=2),
        nbformat.v4.new_code_cell("print(\"done\")", id="after", execution_count=3,
                                  outputs=[nbformat.v4.new_output("stream", name="stdout",
                                                                  text="done\n")]),
    ]
    name = "zz_progress_bar.ipynb"
    path = lab.root / name
    nbformat.write(nb, path)
    expected = _expected(path)
    page.locator(".jp-DirListing-item", has_text=name).wait_for(timeout=30_000)
    page.locator(".jp-DirListing-item", has_text=name).dblclick()
    _tab(page, name).click()
    lab.kernel_idle(name)
    _menu(page, "Run", "Run All Cells")
    panel = page.locator(".jp-NotebookPanel:not(.lm-mod-hidden)")
    bar = panel.locator(".widget-hprogress")
    bar.first.wait_for(timeout=60_000)                 # the bar is shown while it runs
    panel.locator(".jp-OutputArea-output", has_text="done").wait_for(timeout=60_000)
    after = _autosaved(lab, page, name)
    assert bar.count() == 0                            # and gone when done
    diff = "".join(difflib.unified_diff(expected.decode().splitlines(True),
                                        after.decode().splitlines(True), n=1))
    assert after == expected, f"a progress bar left {name} changed:\n{diff[:3000]}"
