# The main job: the seed's experiments end to end through the RTL (co-simulation), with the
# report in build/demo/report.md. DEMO_ARGS passes options to psdrx.demo.report, e.g.
#   make demo DEMO_ARGS="--scenarios spiral_tone,triangle --client arm --sweep-trials 10"
# The fault cases (docs/faults.md) run by default (--faults all, about 1.5 min of the total);
#   make demo DEMO_ARGS="--faults none"          without them
#   make demo DEMO_ARGS="--bench-trials 0"       without the bench-error section (about 40 s)
#   make demo DEMO_ARGS="--scenarios= --faults fault_restart --sweep-trials 0"   one alone
DEMO_ARGS ?=
.PHONY: demo
demo: $(COSIM_BIN) sw-host sw-arm ## the main job: the seed's experiments through the RTL -> build/demo/report.md
	$(PY) -m psdrx.demo.report --server $(COSIM_BIN) --out $(BUILD)/demo $(DEMO_ARGS)
