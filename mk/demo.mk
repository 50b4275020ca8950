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

# where the demo's moving-Gold and multi-agent positions lose against the CRLB (one
# experiment per hypothesis, bit-exact models; docs/gold_path.md, docs/tone_path.md)
.PHONY: bench-excess
bench-excess: $(SETUP) ## moving-Gold and multi-tone excess over the CRLB, per hypothesis -> build/bench/excess.json
	@mkdir -p $(BUILD)/bench
	$(PY) -m psdrx.bench.excess --out $(BUILD)/bench/excess.json
BENCH_TARGETS += bench-excess

# tone and Gold agents on one receiver at once, 20 dB near-far, one case per interference
# path (bit-exact models; docs/tone_path.md "Tones beside Gold codes")
.PHONY: bench-mixed
bench-mixed: $(SETUP) ## four tones + four Gold codes at once, 20 dB near-far: RMSE/CRLB per agent -> build/bench/mixed.json
	@mkdir -p $(BUILD)/bench
	$(PY) -m psdrx.bench.mixed --out $(BUILD)/bench/mixed.json
BENCH_TARGETS += bench-mixed
