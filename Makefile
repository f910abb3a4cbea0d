# Two jobs for a new user (see README):
#   make book   builds the whole book at paper scale (COMPANION_PROFILE=full) into _build/html
#   make test   unit tests + every notebook under the small ci profile + a clean -W book build
#   make pdf    the whole book as one PDF (_build/companion.pdf), offline, after make book
#   make lab    JupyterLab on notebooks/, each .md chapter opening as a notebook (profile ci by default)
PYTHON   ?= python3.11
VENV     := .venv
PY       := $(VENV)/bin/python
# Elsewhere than this machine, torch==2.13.0+cpu comes from the PyTorch CPU index:
#   make book PIP_ARGS="--extra-index-url https://download.pytorch.org/whl/cpu"
PIP_ARGS ?=
STAMP    := $(VENV)/.installed

# The floating-point code paths, pinned for every process (kernels too) before NumPy or
# PyTorch loads; companion/numerics.py says why (and why MKL is left alone). A value
# already in the environment wins.
export ATEN_CPU_CAPABILITY ?= avx2
export ONEDNN_MAX_CPU_ISA ?= AVX2
export OPENBLAS_CORETYPE ?= Haswell

.PHONY: book pdf test lab venv browser-deps clean clean-cache draws

venv: $(STAMP)

# Byte-code is written when a module is first imported, not at install: pip's compile step
# compiles every module of every package (about 70 s here), most of which no process imports.
# Where PYTHONDONTWRITEBYTECODE is set (as on this machine) nothing would be cached at all and
# every process would compile torch & co. anew, so it is unset for everything make runs.
unexport PYTHONDONTWRITEBYTECODE
$(STAMP): environment.lock pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --no-compile --upgrade pip
	$(PY) -m pip install --quiet --no-compile $(PIP_ARGS) -r environment.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# jupyter-cache re-executes a chapter only when its own cells change; a chapter's output
# also depends on the package and on the committed results it reads (the reference file,
# the draws files), so a changed src/companion, results/ or lock re-executes every chapter
# (the expensive stages stay cached in artifacts/ under their own keys). Every cached stage
# is built (python -m companion all, two processes where the work splits, the tuned drivers
# in a lower-priority child beside the experts: companion.cli.commands.BACKGROUND) while the chapters
# run, up to four at a time, into the build's jupyter-cache (companion.cli.chapters):
# a chapter that needs a stage not yet built waits for it (artifacts' build lock), and the
# chapters run at the lowest priority (nice), so they fill the cores the stages leave idle
# without slowing the stages down. The reproduction chapter, which tabulates
# the stages' costs, runs once they are all built; jupyter-book renders the chapters from
# the cache. Then the fresh
# results are compared with results/reference-full-<machine>.json (companion.reference; this
# kind of CPU's file, else another kind's in the cross-machine mode): a result that
# moved beyond its tolerance fails the build with the table of differences.
book: $(STAMP)
	@start=$$(date +%s); \
	digest=$$(find src/companion results -name '*.py' -o -name '*.json' | sort | xargs cat environment.lock | sha256sum | cut -c1-16); \
	if [ ! -f _build/.src-digest ] || [ "$$(cat _build/.src-digest)" != "$$digest" ]; then \
	  echo "make book: src/companion, results/ or environment.lock changed since the last successful build (or none is known): every chapter is re-executed"; \
	  rm -rf _build/.jupyter_cache _build/.doctrees; fi; \
	mkdir -p _build; \
	COMPANION_PROFILE=full COMPANION_PROGRESS=$$( [ -t 2 ] && echo 1 || echo 0 ) OMP_NUM_THREADS=1 \
	  $(PY) -m companion all --profile full & stages=$$!; \
	COMPANION_PROFILE=full COMPANION_PROGRESS=0 OMP_NUM_THREADS=1 \
	  nice -n 19 $(PY) -m companion.cli.chapters --cache _build/.jupyter_cache --jobs 4 --all-but-last; rc=$$?; \
	[ $$rc = 0 ] || kill $$stages 2>/dev/null; \
	wait $$stages; src=$$?; \
	[ $$rc = 0 ] && [ $$src = 0 ] || { echo "make book: chapters exit $$rc, stages exit $$src"; exit 1; }; \
	COMPANION_PROFILE=full COMPANION_PROGRESS=0 OMP_NUM_THREADS=1 \
	  $(PY) -m companion.cli.chapters --cache _build/.jupyter_cache --jobs 2 || exit 1; \
	COMPANION_PROFILE=full COMPANION_PROGRESS=0 OMP_NUM_THREADS=1 $(VENV)/bin/jupyter-book build . || exit 1; \
	echo "$$digest" > _build/.src-digest; \
	echo "make book: $$(( $$(date +%s) - start )) s wall-clock (profile full)"; \
	COMPANION_PROFILE=full OMP_NUM_THREADS=1 $(PY) -m companion check --profile full; rc=$$?; \
	if [ $$rc = 3 ]; then \
	  echo "make book: the book is built; a results file above is stale (chapter 11 says so): run make draws"; \
	elif [ $$rc != 0 ]; then \
	  echo "make book: results moved beyond tolerance of the file named above (what to do if"; \
	  echo "  the change is deliberate is printed above it)"; exit 1; fi

# Five draws of the racing chain at the full profile (pipeline seeds 0-4, each cached under its
# seed), pooled, into results/draws-full-<machine>.json (one file per kind of CPU: other kernels
# train other experts): commit the file. About eight minutes a draw on a 2-core machine
# (measured on the AMD EPYC: 1,951 s for four draws, the draw of seed 0 already cached). make book shows this machine's file only
# while its draw 0 is the build's own, and another machine's only if made by the same code
# (companion.studies.draws.for_book).
draws: $(STAMP)
	COMPANION_PROFILE=full COMPANION_PROGRESS=$$( [ -t 2 ] && echo 1 || echo 0 ) OMP_NUM_THREADS=1 \
	  $(PY) -m companion draws --profile full --seeds 0 1 2 3 4 \
	  --json "$$($(PY) -c 'from companion.pipeline.profiles import Config; from companion.studies import draws; print(draws.file(Config("full")))')"

# One PDF of the whole book, offline: the single-page HTML of the same executed notebooks
# (jupyter-cache), printed by headless Chromium. Sphinx writes the root page (book/intro) with
# links relative to the folder's top, so it is printed from a copy placed there.
pdf: book browser-deps
	COMPANION_PROFILE=full COMPANION_PROGRESS=0 OMP_NUM_THREADS=1 $(VENV)/bin/jupyter-book build --builder singlehtml .
	cp _build/singlehtml/book/intro.html _build/singlehtml/companion.html
	$(PY) -m companion.cli.pdf _build/singlehtml/companion.html _build/companion.pdf

# JupyterLab on the chapters. jupytext's viewer opens a .md chapter as a notebook; autosave is
# off so that opening or running a chapter never rewrites its .md (save with Ctrl+S to keep an
# edit). Both settings go into the venv's labconfig, not into your home folder. As root, --allow-root.
LAB_SETTINGS := $(VENV)/etc/jupyter/labconfig/default_setting_overrides.json
COMPANION_PROFILE ?= ci
LAB_ARGS ?=
lab: $(STAMP)
	$(VENV)/bin/jupytext-config --settings-file $(LAB_SETTINGS) set-default-viewer markdown myst
	$(PY) -c 'import json, pathlib, sys; p = pathlib.Path(sys.argv[1]); s = json.loads(p.read_text()); \
	  s.setdefault("@jupyterlab/docmanager-extension:plugin", {})["autosave"] = False; \
	  p.write_text(json.dumps(s, indent=2) + "\n")' $(LAB_SETTINGS)
	COMPANION_PROFILE=$(COMPANION_PROFILE) $(VENV)/bin/jupyter lab --notebook-dir=notebooks \
	  $$( [ "$$(id -u)" = 0 ] && echo --allow-root ) $(LAB_ARGS)

# Debian's chromium + chromedriver for the browser test (needs root or sudo when missing)
browser-deps:
	@command -v chromium >/dev/null && command -v chromedriver >/dev/null || { \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq chromium chromium-driver >/dev/null; }

# Progress bars are for a terminal or a live kernel: COMPANION_PROGRESS=0 keeps them out of
# the executed chapters (and so out of the built pages).
# The tests run in two processes (pytest-xdist; each test file in one of them, so that a
# chapter's cells run in order in one kernel) beside python -m companion all, which builds
# every cached stage of the ci profile in the order the chapters need them: a test that
# needs a stage still being built waits for it (artifacts' build lock) instead of building
# it again, and the tests run at the lowest priority (nice), so they take only the cores
# the stages leave idle. The JupyterLab test (tests/browser/test_lab.py) needs no built
# book and runs among them; the other browser tests read the built pages, after the build.
# Each chapter is executed once: nbval runs it as a test and stores the executed notebook
# in the build's jupyter-cache (conftest.py), where the -W build finds it by the hash of
# its code cells; a chapter that failed or changed is not found there and is executed
# again. The build's log says which chapters it took from the cache and which it ran.
# Chromium (browser-deps) installs in the background meanwhile where no password is asked
# (root, or when it is already there); else first, in the foreground.
TEST_BUILD := .test_build
CI_ENV   := COMPANION_PROFILE=ci COMPANION_PROGRESS=0 OMP_NUM_THREADS=1
test: $(STAMP)
	rm -rf $(TEST_BUILD) && mkdir -p $(TEST_BUILD)
	@start=$$(date +%s); \
	if [ "$$(id -u)" = 0 ] || { command -v chromium && command -v chromedriver; } >/dev/null; then \
	  $(MAKE) --no-print-directory browser-deps > $(TEST_BUILD)/browser-deps.log 2>&1 & deps=$$!; \
	else $(MAKE) --no-print-directory browser-deps || exit 1; deps=; fi; \
	$(CI_ENV) $(PY) -m companion all --profile ci > $(TEST_BUILD)/stages.log 2>&1 & stages=$$!; \
	if [ -n "$$deps" ]; then wait $$deps || { cat $(TEST_BUILD)/browser-deps.log; kill $$stages; exit 1; }; fi; \
	$(CI_ENV) NBVAL_JUPYTER_CACHE=$(TEST_BUILD)/_build/.jupyter_cache \
	  nice -n 19 $(PY) -m pytest -q -n 2 --dist loadfile --durations=15 tests notebooks book tests/browser/test_lab.py; rc=$$?; \
	wait $$stages; src=$$?; cat $(TEST_BUILD)/stages.log; \
	[ $$rc = 0 ] && [ $$src = 0 ] || { echo "make test: pytest exit $$rc, stages exit $$src"; exit 1; }; \
	mid=$$(date +%s); \
	{ $(CI_ENV) $(VENV)/bin/jupyter-book build -W --keep-going --path-output $(TEST_BUILD) . ; \
	  echo $$? > $(TEST_BUILD)/build.rc; } 2>&1 | tee $(TEST_BUILD)/build.log; \
	[ "$$(cat $(TEST_BUILD)/build.rc)" = 0 ] || exit 1; \
	echo "make test: stages and pytest $$(( mid - start )) s, book build $$(( $$(date +%s) - mid )) s;" \
	  "chapters from nbval's cache: $$(grep -c 'Using cached notebook' $(TEST_BUILD)/build.log)," \
	  "executed again by the build: $$(grep -c 'Executing notebook using' $(TEST_BUILD)/build.log)"
	BOOK_HTML=$(TEST_BUILD)/_build/html $(PY) -m pytest -q tests/browser --ignore=tests/browser/test_lab.py

clean:
	rm -rf _build .test_build

clean-cache:
	rm -rf artifacts
