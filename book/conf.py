"""Sphinx configuration of the rendered book (make book; scripts/book.py lays out the pages).

Nothing is executed: myst-nb renders the outputs the committed notebooks store.
Nothing is loaded from a network: MathJax comes from the sphinx-mathjax-offline
wheel and is copied into the build, and no widget or thebe script is added.
"""

project = "Visually observed robots, modelled and controlled"
author = "a reproduction of Pereira, Campos and Aguirre"
copyright = "the authors of this repository"

extensions = ["myst_nb", "sphinx_external_toc", "sphinx_copybutton", "sphinx-mathjax-offline"]
external_toc_path = "_toc.yml"          # written by scripts/book.py from the notebooks present
exclude_patterns = ["_build", "**.ipynb_checkpoints"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "html_image"]
myst_heading_anchors = 3
nb_execution_mode = "off"
# A stored widget has no state to show without a kernel: render the picture the panel
# stores beside it, and load no widget manager script from a CDN.
nb_mime_priority_overrides = [("html", "application/vnd.jupyter.widget-view+json", None)]
nb_ipywidgets_js = {}

html_theme = "sphinx_book_theme"
html_title = project
html_theme_options = {"home_page_in_toc": True, "show_toc_level": 2,
                      "use_download_button": False, "use_fullscreen_button": False}
html_context = {"default_mode": "auto"}   # the theme's script expects one (else a console error)
html_copy_source = False
html_show_sourcelink = False
# The column's width, code size, wrapped outputs and tables (book/_static/book.css).
html_static_path = ["_static"]
html_css_files = ["book.css"]
