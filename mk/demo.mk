# The main job. Until the end-to-end co-simulation lands (issue 7), `make demo` regenerates the
# float model's report and prints what it shows.
.PHONY: demo
demo: $(SETUP) model-report ## the main job: run the model report and print its summary
	@echo
	@echo "== psdrx demo: float reference model report =="
	@$(PY) scripts/demo_summary.py $(BUILD)/report/model_report.md
