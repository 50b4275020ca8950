# The emulated Zynq-7000 board (docs/deploy.md, "Rehearsal on the emulated board"): a kernel
# from Debian's linux-source-6.1 with scripts/board/zynq_kernel.config, the device tree
# dts/psdrx-board-emulated.dts, a Debian 12 armhf root file system with systemd and sshd,
# booted by qemu-system-arm -M xilinx-zynq-a9; the deployment and the whole chain run through
# it against the Verilator model of psdrx_top on the host.
BOARD_DIR := $(BUILD)/board
# the kernel and the rootfs are kept in a machine-wide cache keyed by their inputs (like the
# open flow's toolchain), so a fresh clone on the same machine reuses them;
# BOARD_CACHE=$(BUILD)/board-cache keeps them in the clone
BOARD_CACHE ?= /var/cache/psdrx/board
BOARD_SCRIPTS := $(TOP)/scripts/board

.PHONY: board-image board-sim board-stop board-ssh test-board test-board-short
board-image: $(SETUP) ## kernel + device tree + Debian armhf rootfs for qemu -M xilinx-zynq-a9 -> build/board (cached in BOARD_CACHE)
	@mkdir -p $(BOARD_CACHE)/ssh $(BOARD_DIR)/ssh $(BOARD_DIR)/kernel $(BOARD_DIR)/rootfs
	@test -f $(BOARD_CACHE)/ssh/id_ed25519 || ssh-keygen -q -t ed25519 -N "" -C psdrx-board -f $(BOARD_CACHE)/ssh/id_ed25519
	@nice -n 10 bash $(BOARD_SCRIPTS)/build_kernel.sh $(BOARD_CACHE)/kernel
	@bash $(BOARD_SCRIPTS)/build_dtb.sh $(BOARD_CACHE)/kernel/linux $(BOARD_DIR)/kernel/board.dtb
	@nice -n 10 bash $(BOARD_SCRIPTS)/build_rootfs.sh $(BOARD_CACHE)/rootfs $(BOARD_CACHE)/ssh/id_ed25519.pub
	@install -m 0600 $(BOARD_CACHE)/ssh/id_ed25519 $(BOARD_DIR)/ssh/id_ed25519
	@install -m 0644 $(BOARD_CACHE)/ssh/id_ed25519.pub $(BOARD_DIR)/ssh/id_ed25519.pub
	@cp -u $(BOARD_CACHE)/kernel/zImage $(BOARD_DIR)/kernel/
	@cp -u $(BOARD_CACHE)/rootfs/rootfs.img.gz $(BOARD_DIR)/rootfs/

board-sim: board-image ## boot the emulated board headless (console build/board/run/console.log), wait for sshd, print how to log in and deploy
	@bash $(BOARD_SCRIPTS)/board.sh start $(BOARD_DIR)

board-stop: ## stop the emulated board started by make board-sim
	@bash $(BOARD_SCRIPTS)/board.sh stop $(BOARD_DIR)

board-ssh: ## log in to the emulated board started by make board-sim
	@bash $(BOARD_SCRIPTS)/board.sh ssh $(BOARD_DIR)

test-board: board-image $(COSIM_BIN) sw-arm sw-host sw-arm-mqtt ## boot the emulated board, make deploy-app onto it, run the co-simulated chain through its systemd unit (UDP and MQTT out)
	BOARD_CACHE=$(BOARD_CACHE) PYTHONPATH=$(TOP)/sw_site:$(TOP)/sim $(PY) -m pytest -q -p no:cacheprovider \
	  sim/cosim/test_board_image.py sim/cosim/test_board.py

test-board-short: $(SETUP) ## the board's image inputs without building or booting it: kernel fragment resolves, device tree, board.sh errors
	BOARD_CACHE=$(BOARD_CACHE) $(PY) -m pytest -q -p no:cacheprovider sim/cosim/test_board_image.py

# make test runs the short form: on a fresh 2-core machine the full one (kernel and rootfs build,
# boot, deploy, chain) does not fit the CI budget (docs/deploy.md, "Measured here");
# `make test BOARD_TEST=full` runs the full form
BOARD_TEST ?= short
TEST_TARGETS += $(if $(filter short,$(BOARD_TEST)),test-board-short,test-board)
