# sw_arm: the ARM Linux application `psdrx` (C11, CMake) — host and cross builds, tests,
# fuzzing, benchmark and deployment. Docs: docs/app.md.
SW_SRC      := $(TOP)/sw_arm
SW_BUILD    := $(BUILD)/sw
SW_GOLDEN   := $(SW_BUILD)/golden
SW_CMAKE    := cmake -G Ninja -Wno-dev
SW_ARM_TC   := $(SW_SRC)/cmake/arm-linux-gnueabihf.cmake
SW_QEMU     := qemu-arm -cpu cortex-a9
SW_STATIC   ?= ON
# yyjson's source (SW_YYJSON, SW_DEPS: Makefile): fetched again if build/ was removed after
# setup ran.
$(SW_YYJSON)/src/yyjson.c: ## fetch the pinned yyjson source (scripts/setup.sh c)
	@bash $(TOP)/scripts/setup.sh c
SW_SOURCES  := $(shell find $(SW_SRC) -name '*.c' -o -name '*.h' -o -name 'CMakeLists.txt' -o -name '*.cmake' 2>/dev/null)

.PHONY: sw sw-host sw-arm sw-host-asan test-sw test-sw-host test-sw-arm sw-golden

sw: sw-host sw-arm ## build the psdrx application for the host and the ARM board

sw-host: $(SW_DEPS) ## build/host/psdrx (native, -O2)
	@$(SW_CMAKE) -S $(SW_SRC) -B $(BUILD)/host -DPSDRX_YYJSON_DIR=$(SW_YYJSON) -DPSDRX_SANITIZE=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DPSDRX_GOLDEN_DIR=$(SW_GOLDEN) >/dev/null
	@cmake --build $(BUILD)/host

sw-arm: $(SW_DEPS) ## build/arm/psdrx (arm-linux-gnueabihf, cortex-a9 NEON hard-float; SW_STATIC=ON|OFF)
	@$(SW_CMAKE) -S $(SW_SRC) -B $(BUILD)/arm -DPSDRX_YYJSON_DIR=$(SW_YYJSON) -DCMAKE_TOOLCHAIN_FILE=$(SW_ARM_TC) \
	  -DPSDRX_STATIC=$(SW_STATIC) -DPSDRX_GOLDEN_DIR=$(SW_GOLDEN) >/dev/null
	@cmake --build $(BUILD)/arm

sw-host-asan: $(SW_DEPS) ## build/sw/host-asan: native build with ASan + UBSan
	@$(SW_CMAKE) -S $(SW_SRC) -B $(SW_BUILD)/host-asan -DPSDRX_YYJSON_DIR=$(SW_YYJSON) -DPSDRX_SANITIZE=ON \
	  -DCMAKE_BUILD_TYPE=Debug -DPSDRX_GOLDEN_DIR=$(SW_GOLDEN) >/dev/null
	@cmake --build $(SW_BUILD)/host-asan

sw-golden: $(SETUP) ## golden vectors from the numpy reference -> build/sw/golden
	@$(PY) -m psdrx.golden $(SW_GOLDEN)

test-sw-host: sw-host-asan sw-golden ## C unit + golden + CLI tests, native with ASan/UBSan
	@cd $(SW_BUILD)/host-asan && ctest --output-on-failure
	@$(PY) $(SW_SRC)/tests/check_cli.py $(SW_BUILD)/host-asan/psdrx $(SW_GOLDEN) \
	  --fake-pl $(SW_BUILD)/host-asan/fake_pl

test-sw-arm: sw-arm sw-host-asan sw-golden ## the same tests for the ARM build under qemu-arm -cpu cortex-a9
	@cd $(BUILD)/arm && ctest --output-on-failure
	@$(PY) $(SW_SRC)/tests/check_cli.py $(BUILD)/arm/psdrx $(SW_GOLDEN) \
	  --emulator "$(SW_QEMU)" --fake-pl $(SW_BUILD)/host-asan/fake_pl

test-sw: test-sw-host test-sw-arm test-sw-fuzz ## all sw_arm tests (host ASan/UBSan, ARM under qemu, 10 s fuzz per target)
TEST_TARGETS += test-sw

.PHONY: bench-app
bench-app: sw-host ## psdrx solve vs numpy on 1e6 records + valgrind instructions/line -> build/bench/app/app.json; fails below 1e6 lines/s or above 2000 instructions/line
	@$(PY) -m psdrx.bench.app $(BUILD)/host $(BUILD)/bench/app
BENCH_TARGETS += bench-app

# Bounded libFuzzer runs, one per input surface: records (JSON line parser + solve +
# formatter + config), sock (the sock: client and the run loop against a hostile PL), replay
# (the trace parser), calib (capture lines, electrical calibration, plane template), lines
# (solve's line splitter: chunking, over-long lines, linear scan). Another
# target joins by adding fuzz/fuzz_NAME.c (CMakeLists.txt), NAME to SW_FUZZ_TARGETS and its
# corpus rule to SW_FUZZ_CORPUS_<NAME>. FUZZ_SECONDS per target.
FUZZ_SECONDS       ?= 60
SW_FUZZ_SHORT      ?= 10
SW_FUZZ_TARGETS    := records sock replay calib lines
SW_FUZZ_DIR        := $(SW_BUILD)/fuzz
SW_FUZZ_CORPUS_records = sed -n 1,200p $(SW_GOLDEN)/solve_*.jsonl | split -l 1 - $(1)/line-; \
	cp $(SW_GOLDEN)/solve_*.cfg.json $(1)/
SW_FUZZ_CORPUS_sock    = $(PY) $(SW_SRC)/fuzz/seeds.py sock $(1)
SW_FUZZ_CORPUS_replay  = $(PY) $(SW_SRC)/fuzz/seeds.py replay $(1)
SW_FUZZ_CORPUS_calib   = $(PY) $(SW_SRC)/fuzz/seeds.py calib $(1)
SW_FUZZ_CORPUS_lines   = sed -n 1,40p $(SW_GOLDEN)/solve_*.jsonl > $(1)/golden
define SW_FUZZ_RUN
	@CC=clang $(SW_CMAKE) -S $(SW_SRC) -B $(SW_FUZZ_DIR) -DPSDRX_YYJSON_DIR=$(SW_YYJSON) -DPSDRX_FUZZ=ON -DPSDRX_TESTS=OFF \
	  -DCMAKE_BUILD_TYPE=Debug >/dev/null
	@cmake --build $(SW_FUZZ_DIR) $(foreach t,$(SW_FUZZ_TARGETS),--target fuzz_$(t))
	@set -e -o pipefail; $(foreach t,$(SW_FUZZ_TARGETS), \
	  rm -rf $(SW_FUZZ_DIR)/corpus-$(t); mkdir -p $(SW_FUZZ_DIR)/corpus-$(t); \
	  $(call SW_FUZZ_CORPUS_$(t),$(SW_FUZZ_DIR)/corpus-$(t)); \
	  echo "[fuzz] fuzz_$(t) for $(1) s"; \
	  (cd $(SW_FUZZ_DIR) && ./fuzz_$(t) -max_total_time=$(1) -timeout=10 -max_len=4096 \
	    -print_final_stats=1 corpus-$(t) 2>&1 | tail -n 4);)
endef
.PHONY: fuzz test-sw-fuzz
fuzz: $(SW_DEPS) sw-golden ## libFuzzer (clang, ASan/UBSan) on every input surface (records, sock, replay, calib, lines) for FUZZ_SECONDS each (default 60)
	$(call SW_FUZZ_RUN,$(FUZZ_SECONDS))

test-sw-fuzz: $(SW_DEPS) sw-golden ## short bounded fuzz run (SW_FUZZ_SHORT = 10 s per target) for make test
	$(call SW_FUZZ_RUN,$(SW_FUZZ_SHORT))

# Deployment to a MicroZed (docs/deploy.md). BOARD and CONFIG reach deploy.sh through the
# environment (never through the recipe's shell parsing); without BOARD make stops before
# building anything. DEPLOY_ARGS are deploy.sh options, split into words by the shell.
BOARD       ?=
CONFIG      ?=
DEPLOY_ARGS ?=
ifneq ($(filter deploy deploy-app,$(MAKECMDGOALS)),)
ifeq ($(strip $(value BOARD)),)
$(error deploy: set BOARD=user@host (e.g. make deploy BOARD=root@microzed))
endif
endif
.PHONY: deploy deploy-app test-deploy
deploy deploy-app: export PSDRX_DEPLOY_BOARD := $(value BOARD)
deploy deploy-app: export PSDRX_DEPLOY_CONFIG := $(value CONFIG)
deploy: sw-arm sw-host $(DTBO) ## copy psdrx, bitstream, overlay, config, units to BOARD=user@host and start (DEPLOY_ARGS=--prefix DIR ...)
	@$(SW_SRC)/deploy/deploy.sh "$$PSDRX_DEPLOY_BOARD" $${PSDRX_DEPLOY_CONFIG:+--config "$$PSDRX_DEPLOY_CONFIG"} \
	  --bitstream '$(BUILD)/vivado/microzed$(or $(MICROZED),7010)/psdrx.bit.bin' \
	  --overlay '$(BUILD)/dts/psdrx-overlay.dtbo' $(DEPLOY_ARGS)

deploy-app: sw-arm sw-host ## the application alone (no bitstream/overlay: PL loaded at boot) to BOARD=user@host
	@$(SW_SRC)/deploy/deploy.sh "$$PSDRX_DEPLOY_BOARD" $${PSDRX_DEPLOY_CONFIG:+--config "$$PSDRX_DEPLOY_CONFIG"} \
	  --no-bitstream $(DEPLOY_ARGS)

test-deploy: sw-arm sw-host ## deploy over ssh to a loopback sshd into a staging root: files, directory modes, no injection, user, units (verify, security exposure)
	@$(SW_SRC)/deploy/test_deploy.sh $(BUILD)
TEST_TARGETS += test-deploy
