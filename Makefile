# mcsensors: two commands for everybody (`make lab`, `make test`), a few more for instructors.
# Needs only Python >= 3.11 and make; everything else is installed into .venv from the package index.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
UV_VERSION := 0.13.8
# Tests run on all cores; PYTEST_ARGS="-k accelerometer -x" to narrow them down.
PYTEST_ARGS ?=
# nbgrader reads nbgrader_config.py in the course root and finds alembic etc. on PATH.
export PATH := $(CURDIR)/$(BIN):$(PATH)

.DEFAULT_GOAL := help
.PHONY: help lab test setup lock exercises secret autograde feedback dryrun clean student-edition figures

help:
	@echo "make lab        set up .venv (first time only) and open JupyterLab on your workspace work/"
	@echo "                (the same as: python lab.py; on Windows: py lab.py)"
	@echo "                (INSTRUCTOR=1 also shows nbgrader's Formgrader and Create Assignment)"
	@echo "make test       set up .venv (first time only) and run the whole test suite"
	@echo "make exercises  instructors: regenerate exercises/ from solutions/ with nbgrader"
	@echo "make secret     instructors: create this term's grading secret (outside the repository)"
	@echo "make autograde SUBMISSIONS=<dir>   grade <dir>/<student>/<assignment>/*.ipynb, write grades.csv"
	@echo "                (JOBS=N parallel batches, default one per core; SANDBOX=auto|require|landlock|off)"
	@echo "make feedback   instructors: HTML feedback (hidden tests removed), grades CSV, per-task summary"
	@echo "make dryrun     instructors: grade a generated class of STUDENTS (40) per assignment"
	@echo "                (SERIAL=1 grades it a second time with one worker and compares)"
	@echo "make figures    instructors: every lecture figure as PNG and SVG in an HTML gallery"
	@echo "                (OUTDIR=build/figures; ONLY=\"04 05\" for some lectures)"
	@echo "make student-edition DEST=<dir>   instructors: build or update the students' edition (a git repo)"
	@echo "make lock       refresh requirements.lock and requirements-test.lock after editing pyproject.toml"
	@echo "make clean      remove .venv, caches and grading output"

# The set-up lives in lib/mcsensors/lab.py (`python lab.py`, for students without make): it creates
# .venv and syncs it to requirements.lock (runtime) or requirements-test.lock (runtime + test tools),
# only when a lock, pyproject.toml or the JupyterLab settings changed.
setup:
	@$(PYTHON) lab.py --setup-only

# LAB_ARGS passes more options to JupyterLab and LAB_COURSE serves the workspace of another clone
# (the browser tests choose port, token and a scratch clone).
LAB_ARGS ?=
LAB_COURSE ?=

# Students get their workspace work/ without nbgrader's instructor panels; INSTRUCTOR=1 serves the
# repository with them.
lab:
	$(PYTHON) lab.py $(if $(INSTRUCTOR),--instructor) $(if $(LAB_COURSE),--course "$(LAB_COURSE)") $(LAB_ARGS)

test:
	@$(PYTHON) lab.py --setup-only --test
	$(BIN)/python -m pytest -n auto --dist loadgroup $(PYTEST_ARGS)

# Two locks, the test one constrained by the runtime one, so both pin the same versions.
lock:
	@test -x $(BIN)/uv || { $(PYTHON) -m venv $(VENV) && $(BIN)/python -m pip install --quiet uv==$(UV_VERSION); }
	$(BIN)/uv pip compile pyproject.toml --python-version 3.11 --universal --quiet -o requirements.lock
	$(BIN)/uv pip compile pyproject.toml --extra test -c requirements.lock --python-version 3.11 --universal \
		--quiet -o requirements-test.lock

# ---- instructors -------------------------------------------------------------------------
ASSIGNMENTS := $(notdir $(wildcard solutions/[0-9]*))

exercises: setup
	@for a in $(ASSIGNMENTS); do \
		$(BIN)/nbgrader generate_assignment $$a --force --log-level=WARN || exit 1; \
		echo "released $$a -> exercises/$$a"; \
	done

# Grading runs JOBS batches at once (default: one per core) inside the sandbox of
# lib/mcsensors_instructor/sandbox.py; SANDBOX=off grades unconfined (see INSTRUCTORS.md).
JOBS ?=
SANDBOX ?= auto
STUDENTS ?= 40

# This term's secret, outside the repository: hidden checks draw their inputs from it.
secret: setup
	$(BIN)/python -m mcsensors_instructor.verdicts new

autograde: setup
	@test -n "$(SUBMISSIONS)" || { echo "usage: make autograde SUBMISSIONS=<dir with <student>/<assignment>/*.ipynb>"; exit 2; }
	$(BIN)/python -m mcsensors_instructor.course autograde "$(SUBMISSIONS)" --sandbox=$(SANDBOX) $(if $(JOBS),--jobs=$(JOBS))

feedback: setup
	$(BIN)/python -m mcsensors_instructor.course feedback $(if $(SUBMISSIONS),--submissions "$(SUBMISSIONS)")

dryrun: setup
	$(BIN)/python -m mcsensors_instructor.course dryrun --students $(STUDENTS) $(if $(JOBS),--jobs=$(JOBS)) $(if $(SERIAL),--serial)

# Every lecture figure, PNG and SVG, with its cell and caption in OUTDIR/index.html (git-ignored).
OUTDIR ?= build/figures
ONLY ?=
figures: $(STAMP)
	$(BIN)/python tools/figures.py "$(OUTDIR)" $(if $(ONLY),--only $(ONLY))

# The students' edition: a git repository of its own without solutions, hidden checks or grading
# tools (tools/student_edition.py). Re-running it on the same DEST adds one commit students `git pull`.
student-edition:
	@test -n "$(DEST)" || { echo "usage: make student-edition DEST=<folder of the students' repository>"; exit 2; }
	$(PYTHON) tools/student_edition.py "$(DEST)"

clean:
	rm -rf $(VENV) .pytest_cache autograded feedback submitted gradebook.db grades.csv \
		grades-summary.csv grades-summary.png grades-flags.csv
	find . -name __pycache__ -prune -exec rm -rf {} +
