# Site: many receivers over MQTT, the fusion service psdrx-site (sw_site/psdrx_site), its live
# view, the site demo and benchmark. Docs: docs/site.md.
SITE_DIR    := $(TOP)/sw_site
SITE_PY     := PYTHONPATH=$(SITE_DIR):$(TOP)/sim $(PY)
# the ARM build with MQTT: libmosquitto has no static archive in Debian, so this one is linked
# dynamically (the default static sw-arm build has no MQTT)
SW_ARM_MQTT := $(BUILD)/arm-mqtt

.PHONY: sw-arm-mqtt site-native test-site demo-site bench-site

sw-arm-mqtt: $(SW_DEPS) ## build/arm-mqtt/psdrx: the ARM build with MQTT (dynamic: libmosquitto1:armhf on the board)
	@$(SW_CMAKE) -S $(SW_SRC) -B $(SW_ARM_MQTT) -DPSDRX_YYJSON_DIR=$(SW_YYJSON) -DCMAKE_TOOLCHAIN_FILE=$(SW_ARM_TC) \
	  -DPSDRX_STATIC=OFF -DPSDRX_TESTS=OFF -DPSDRX_MQTT=ON >/dev/null
	@cmake --build $(SW_ARM_MQTT) --target psdrx

site-native: $(SW_DEPS) ## build/native/libpsdrx_fusion-*.so: the fusion's compiled hot path (sw_site/native, yyjson, libmosquitto)
	@$(SITE_PY) -c "from psdrx_site import cfusion; print(cfusion.build())"

test-site: sw-host sw-arm-mqtt site-native ## site test: mosquitto (plain and TLS) + psdrx run --mqtt (host, ARM under qemu) + fusion (reference and compiled) + headless Chromium + faults
	@cmake --build $(BUILD)/host --target fake_pl
	PSDRX_ARM_MQTT=$(SW_ARM_MQTT)/psdrx $(SITE_PY) -m pytest -q -p no:cacheprovider $(SITE_DIR)/tests
TEST_TARGETS += test-site

demo-site: $(COSIM_BIN) sw-host site-native ## site demo: broker, 4 receivers (1 through the RTL), fusion, faults -> build/site/report.md
	rm -rf $(BUILD)/site
	$(SITE_PY) -m psdrx_site.demo --server $(COSIM_BIN) --psdrx $(BUILD)/host/psdrx --out $(BUILD)/site

bench-site: sw-host site-native ## 20 receivers x 4 agents at 1000 sets/s through mosquitto into one fusion process -> build/bench/site.json
	$(SITE_PY) -m psdrx_site.bench --out $(BUILD)/bench
BENCH_TARGETS += bench-site
