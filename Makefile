# flightcheck — the two commands a newcomer needs are `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SCENARIO ?= scenarios/paper-fig15.toml
OUT ?= out

.PHONY: venv test lint typecheck pytest demo bench bench-verdicts bench-airframes clean screenshot plotly-js

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

lint: venv
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/lint-imports

typecheck: venv
	$(BIN)/mypy

pytest: venv
	$(BIN)/pytest -q

test: lint typecheck pytest

demo: venv
	@mkdir -p $(OUT)
	$(BIN)/flightcheck plan $(SCENARIO) -o $(OUT)/plan.json --png $(OUT)/plan.png
	$(BIN)/flightcheck fly $(SCENARIO) -o $(OUT)/run.mcap --json $(OUT)/verdict.json

# docs/review.png: paper-fig14 flown, its log turned into a .rrd and rendered by a headless Rerun
# viewer once the data are in (needs a Vulkan driver, e.g. Debian's mesa-vulkan-drivers);
# docs/report.png: the same log's report page in headless Chromium (Debian's chromium).
screenshot: venv
	@mkdir -p $(OUT) docs
	$(BIN)/flightcheck fly scenarios/paper-fig14.toml -o $(OUT)/paper-fig14.mcap
	$(BIN)/flightcheck report $(OUT)/paper-fig14.mcap --out $(OUT)/paper-fig14.html --screenshot docs/report.png --window 1400x2300
	$(BIN)/flightcheck view $(OUT)/paper-fig14.mcap --save $(OUT)/paper-fig14.rrd --screenshot docs/review.png

# The report's plotly.js: the official basic bundle from npm, checked against the sha256 the code names.
PLOTLY_VERSION = 4.2.0
plotly-js:
	@tmp=$$(mktemp -d) && cd $$tmp && npm pack --silent plotly.js-basic-dist-min@$(PLOTLY_VERSION) >/dev/null \
	  && tar xzf plotly.js-basic-dist-min-$(PLOTLY_VERSION).tgz \
	  && grep -q "$$(sha256sum package/plotly-basic.min.js | cut -d' ' -f1)" $(CURDIR)/src/flightcheck/report/render.py \
	  && cp package/plotly-basic.min.js $(CURDIR)/src/flightcheck/report/static/ \
	  && cp package/LICENSE $(CURDIR)/src/flightcheck/report/static/plotly-LICENSE.txt \
	  && echo "plotly.js basic $(PLOTLY_VERSION): sha256 as named in report/render.py"; rm -rf $$tmp

bench: venv
	$(BIN)/python benchmarks/bench_planner.py
	$(BIN)/python benchmarks/bench_sim.py
	$(BIN)/python benchmarks/bench_log.py
	$(BIN)/python benchmarks/bench_view.py
	$(BIN)/python benchmarks/bench_report.py
	$(BIN)/python benchmarks/bench_batch.py
	$(BIN)/python benchmarks/bench_batch.py --campaign
	$(BIN)/python benchmarks/bench_campaign.py --sequential --memory
	$(BIN)/python benchmarks/bench_foreign.py
	$(BIN)/python benchmarks/bench_separation.py
	$(BIN)/python benchmarks/bench_startup.py

# verdict quality: ~470 flights (the Aerosonde and the c172x) on 2 Dask workers (about 25-35 min), niced
bench-verdicts: venv
	nice -n 10 $(BIN)/python benchmarks/bench_verdicts.py --jobs 2

# every airframe card on paper-fig14, calm / light / moderate (~60 flights, 2-3 min)
bench-airframes: venv
	nice -n 10 $(BIN)/python benchmarks/bench_airframes.py --jobs 2 --seeds 3

clean:
	rm -rf $(OUT) .pytest_cache .mypy_cache .ruff_cache
