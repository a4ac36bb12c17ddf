# make setup: find Python 3.12 (PATH or pyenv), create .venv, install twin with its test extras, and chromium.
# make demo / make test / make bench call it first.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup chromium demo test bench soak clean

setup: $(STAMP) chromium

# The page test renders scene.html in headless Chromium (Debian's package): installed here where root and apt-get
# allow it; elsewhere a line says so, and that test fails with the same advice.
chromium:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make setup: installing chromium (apt-get) for the page test"; \
	    export DEBIAN_FRONTEND=noninteractive; \
	    apt-get install -y -q chromium >/dev/null 2>&1 || { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; } || \
	      echo "make setup: apt-get could not install chromium (offline?); the page test will fail until it is installed" >&2; \
	  else \
	    echo "make setup: chromium is not installed and cannot be from here (needs root and apt-get); the page test will fail until it is (apt-get install chromium)" >&2; \
	  fi; }

$(STAMP): pyproject.toml
	@root="$$(pyenv root 2>/dev/null || echo $${PYENV_ROOT:-$$HOME/.pyenv})"; \
	PY312=""; \
	for cand in "$$(command -v python3.12 2>/dev/null)" $$(ls -d $$root/versions/3.12.*/bin/python3.12 2>/dev/null | sort -rV); do \
	  if [ -n "$$cand" ] && "$$cand" -c 'import sys; assert sys.version_info[:2] == (3, 12)' >/dev/null 2>&1; then \
	    PY312="$$cand"; break; \
	  fi; \
	done; \
	if [ -z "$$PY312" ]; then \
	  echo "make setup: Python 3.12 not found (looked on PATH and in pyenv's versions/3.12.*); install it, e.g. 'pyenv install 3.12'" >&2; \
	  exit 1; \
	fi; \
	echo "using $$PY312"; \
	[ -x $(PY) ] || "$$PY312" -m venv $(VENV); \
	$(PY) -m pip install --quiet --upgrade pip && \
	$(PY) -m pip install --quiet -e '.[test]' && touch $(STAMP)

demo: setup
	$(VENV)/bin/twin experiment table1 scenarios/polygon2d.yaml --repeats 2 --densities 0.3 --out runs/demo-table1 --jobs 2
	$(VENV)/bin/twin run scenarios/museum.yaml --map unknown --out runs/demo-museum
	@echo "demo written to runs/demo-table1 (table1.md, fig4.png) and runs/demo-museum (result.json, coverage.png, views/, map.bt, replay.html)"

test: setup
	$(PY) -m pytest -n 2 tests

bench: setup
	$(PY) bench/run.py

soak: setup
	$(PY) bench/soak.py --out runs/soak --jobs 2

clean:
	rm -rf $(VENV) runs .pytest_cache
