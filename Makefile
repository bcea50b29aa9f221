# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench codegen docs setup mutate clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,nb,docs,mutate]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/fjr report --out report
	@echo "open report/index.html (or read report/report.md)"

test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check fjr_symbolic tests benchmarks
	$(VENV)/bin/mypy

# Each benchmark writes benchmarks/results/<name>.json and .md (the tables the docs include).
bench: $(STAMP)
	$(PY) benchmarks/bench_cli.py
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_codegen.py
	$(PY) benchmarks/bench_verify.py
	$(PY) benchmarks/bench_tune.py
	$(PY) benchmarks/bench_target.py
	$(PY) benchmarks/bench_laws.py
	$(PY) benchmarks/bench_cluster.py
	$(PY) benchmarks/bench_robustness.py
	$(PY) benchmarks/bench_panel.py
	$(PY) benchmarks/bench_urdf.py
	$(PY) benchmarks/bench_identify.py

# The docs site (docs/, Sphinx): warnings are errors; FJR_DOCS_EXECUTE=1 also executes the notebooks.
docs: $(STAMP)
	$(PY) -m sphinx -b html -W --keep-going -q -d docs/_build/doctrees docs docs/_build/html
	@echo "open docs/_build/html/index.html"

# Mutation testing (mutmut, [tool.mutmut] in pyproject.toml; not in CI: slow): writes benchmarks/results/mutate.md.
# MODULES=... restricts it to modules, folders or module.py::function of the package (default: every core module).
MODULES ?=
mutate: $(STAMP)
	nice -n 10 $(PY) benchmarks/bench_mutate.py $(if $(MODULES),--modules $(MODULES))

codegen: $(STAMP)
	$(VENV)/bin/fjr codegen --out codegen/nankai_2dof
	$(VENV)/bin/fjr codegen --out codegen/nankai_2dof_single --precision single

clean:
	rm -rf $(VENV) build *.egg-info docs/_build docs/api/generated
