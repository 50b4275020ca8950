# Reference model (sim/psdrx): scenario simulator, float receiver, CRLB, reports.
# The tests of the models, the generators and the tools live in sim/tests and run in the
# aggregate `test-py` (pytest).

REPORT_DIR := $(BUILD)/report
N ?=

.PHONY: gold-codes model-report test-model

gold-codes: $(SETUP) ## print the Gold code family used everywhere (N=9 or N=10), one code per line
	@if [ "$(N)" != "9" ] && [ "$(N)" != "10" ]; then \
	  echo "gold-codes: set N=9 or N=10 (got N='$(N)')" >&2; exit 2; fi
	@$(PY) -m psdrx.gold_codes $(N)

model-report: $(SETUP) ## writes build/report/model_report.md + PNGs (Table 6/9 analogues, circle, CRLB)
	@mkdir -p $(REPORT_DIR)
	$(PY) -m psdrx.model_report --out $(REPORT_DIR)

test-model: $(SETUP) ## pytest of the models, generators and tools (sim/tests: no HDL simulation)
	$(PY) -m pytest -n $(PYTEST_JOBS) sim/tests $(PYTEST_ARGS)
