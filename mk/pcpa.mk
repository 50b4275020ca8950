# PCPA front end (seed 000): 16-photodiode circular array -- model, bench, 16-channel tone path.
# Owner: PCPA engineer. Python: sim/psdrx/pcpa, tests: sim/tests/test_pcpa*.py, sim/tb/pcpa_*;
# C: sw_arm/src/pcpa*.c (built by sw_arm/cmake/pcpa.cmake), docs/pcpa.md.

# The same tone-path RTL built for the array: 16 channels, 1 MS/s per channel (DECIM = 5 ->
# 200 kS/s filter rate), four tone bands.
PCPA_TONE_SRC := $(if $(TONE_SRC),$(TONE_SRC),hdl/tone/psdrx_tone_path.v hdl/tone/psdrx_cic_decim.v \
                 hdl/tone/psdrx_iir_bank.v hdl/tone/psdrx_sumsq.v hdl/common/psdrx_sat_shift.v)
PCPA_TONE_G   := -GNCH=16 -GNBANDS=4 -GDECIM=5
PCPA_TONE_CH  := -chparam NCH 16 -chparam NBANDS 4 -chparam DECIM 5
$(eval $(call hdl_block,tone_path_16ch,psdrx_tone_path,$(PCPA_TONE_SRC),$(PCPA_TONE_G),$(PCPA_TONE_CH)))

.PHONY: test-pcpa bench-pcpa test-pcpa-c
test-pcpa: $(SETUP) ## PCPA model tests and the 16-channel tone-path cocotb test (Icarus + Verilator)
	$(PY) -m pytest -n $(PYTEST_JOBS) sim/tests/test_pcpa.py $(wildcard sim/tests/test_pcpa_*.py) $(wildcard sim/tb/pcpa_*)

bench-pcpa: $(SETUP) pcpa-dev-rel ## PCPA bearing (LS/FD vs noise, reflection, tilt), room localisation, C estimates/s -> build/bench/pcpa.json
	@mkdir -p $(BUILD)/bench
	@$(PY) -m psdrx.pcpa.vectors $(PCPA_DEV)/rel/pcpa_golden >/dev/null
	@bin=$$(ls $(PCPA_DEV)/rel/test_pcpa $(PCPA_DEV)/rel/sw/test_pcpa 2>/dev/null | head -1); \
	  $$bin $(PCPA_DEV)/rel/pcpa_golden --bench > $(BUILD)/bench/pcpa_c.json
	$(PY) -m psdrx.pcpa.bench --out $(BUILD)/bench/pcpa.json --c-bench $(BUILD)/bench/pcpa_c.json
BENCH_TARGETS += bench-pcpa

# C: until sw_arm/CMakeLists.txt includes cmake/pcpa.cmake, build the application with it
# from a wrapper project in build/pcpa-dev (host, ASan + UBSan) and run the PCPA ctest.
PCPA_DEV := $(BUILD)/pcpa-dev
test-pcpa-c: $(SETUP) pcpa-dev-src ## PCPA C estimators/locate/CLI vs numpy golden vectors (cmocka, ASan/UBSan, ARM under qemu)
	@cmake -G Ninja -Wno-dev -S $(PCPA_DEV)/src -B $(PCPA_DEV)/host -DPSDRX_SANITIZE=ON \
	  -DCMAKE_BUILD_TYPE=Debug >/dev/null
	@cmake --build $(PCPA_DEV)/host --target test_pcpa psdrx
	@cd $(PCPA_DEV)/host && ctest --output-on-failure -R '^pcpa'
	@cmake -G Ninja -Wno-dev -S $(PCPA_DEV)/src -B $(PCPA_DEV)/arm \
	  -DCMAKE_TOOLCHAIN_FILE=$(TOP)/sw_arm/cmake/arm-linux-gnueabihf.cmake -DPSDRX_STATIC=ON >/dev/null
	@cmake --build $(PCPA_DEV)/arm --target test_pcpa
	@cd $(PCPA_DEV)/arm && ctest --output-on-failure -R '^pcpa'
TEST_TARGETS += test-pcpa-c

.PHONY: pcpa-dev-rel pcpa-dev-src
pcpa-dev-src: ## write the wrapper CMake project build/pcpa-dev/src (sw_arm + cmake/pcpa.cmake)
	@mkdir -p $(PCPA_DEV)/src
	@printf '%s\n' 'cmake_minimum_required(VERSION 3.18)' 'project(pcpa_dev C)' \
	  'add_subdirectory($(TOP)/sw_arm sw)' 'enable_testing()' 'set(CMAKE_C_STANDARD 11)' \
	  'set(CMAKE_C_EXTENSIONS OFF)' 'add_compile_definitions(_GNU_SOURCE)' \
	  'add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wno-missing-field-initializers -Werror)' \
	  'if(PSDRX_SANITIZE)' '  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)' \
	  '  add_link_options(-fsanitize=address,undefined)' 'endif()' \
	  'if(NOT TARGET test_pcpa)' '  include($(TOP)/sw_arm/cmake/pcpa.cmake)' 'endif()' \
	  > $(PCPA_DEV)/src/CMakeLists.txt.new
	@cmp -s $(PCPA_DEV)/src/CMakeLists.txt.new $(PCPA_DEV)/src/CMakeLists.txt || \
	  mv $(PCPA_DEV)/src/CMakeLists.txt.new $(PCPA_DEV)/src/CMakeLists.txt

pcpa-dev-rel: $(SETUP) pcpa-dev-src ## build/pcpa-dev/rel: -O2 host build of test_pcpa (for bench-pcpa)
	@cmake -G Ninja -Wno-dev -S $(PCPA_DEV)/src -B $(PCPA_DEV)/rel -DPSDRX_SANITIZE=OFF \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(PCPA_DEV)/rel --target test_pcpa >/dev/null

# Icarus 11 in plain Verilog-2005 mode with the 16-channel parameters
.PHONY: lint-iverilog-pcpa
lint-iverilog-pcpa: $(SETUP) ## iverilog -g2005 elaboration of the tone path with NCH=16, DECIM=5
	@mkdir -p $(BUILD)/lint
	@echo "[lint] iverilog -g2005 tone path NCH=16 DECIM=5"
	@iverilog -g2005 -Wall -o $(BUILD)/lint/tone16.vvp -s psdrx_tone_path \
	  -Ppsdrx_tone_path.NCH=16 -Ppsdrx_tone_path.NBANDS=4 -Ppsdrx_tone_path.DECIM=5 $(PCPA_TONE_SRC)
LINT_TARGETS += lint-iverilog-pcpa
