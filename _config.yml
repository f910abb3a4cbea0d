title: "Learning without Knowing — an executable companion"
author: "The companion's authors, after Liu, Zhang, Shen and Zavlanos (L4DC 2021)"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [".*", "**/.*", ".venv/*", "_build/*", ".test_build/*", "src/*", "tests/*", "benchmarks/*", "artifacts/*", "README.md", ".ci/*", "test-artifacts/*"]

execute:
  execute_notebooks: cache
  timeout: 7200
  allow_errors: false
  stderr_output: remove-warn

bibtex_bibfiles:
  - book/references.bib

html:
  use_repository_button: false
  home_page_in_navbar: true

latex:
  latex_documents:
    targetname: companion.tex

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

sphinx:
  extra_extensions:
    - sphinx_proof
  local_extensions:
    companion_assets: book/_ext
    companion_plotly: book/_ext
    companion_downloads: book/_ext
    companion_provenance: book/_ext   # the footer line on every page: commit, lock, profile, date, machine
  config:
    # offline: MathJax is vendored too (book/_static/mathjax/NOTICE.md)
    mathjax_path: mathjax/tex-chtml.js
    html_context:
      default_mode: light
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    bibtex_reference_style: author_year
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_static_path: ["book/_static"]
    # a wider content column, compact tables and wrapping code for 1280 px screens
    html_css_files: ["companion.css"]
    # ipywidgets offline: require.js and the widget manager are vendored (see book/_static/widgets/NOTICE.md)
    nb_ipywidgets_js:
      widgets/require.js: {}
      widgets/assets-path.js: {}
      widgets/embed-amd.js:
        data-jupyter-widgets-cdn: ""
