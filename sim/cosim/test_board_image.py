"""The emulated Zynq board's image inputs without building or booting it (`make
test-board-short`; also part of `make test-board`):
  1. the kernel fragment scripts/board/zynq_kernel.config resolves in Debian's linux-source-6.1
     with every option it names (`build_kernel.sh --check`: unpack, allnoconfig, merge,
     olddefconfig, option by option);
  2. the board's device tree compiles against the kernel's ZC702 tree with symbols and carries
     the psdrx UIO node of dts/psdrx-base.dtsi (register window, interrupt, FCLK0) and
     FCLK0 kept on;
  3. board.sh refuses to boot without an image, naming what is missing.
"""

import os
import subprocess
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
CACHE = Path(os.environ.get("BOARD_CACHE", "/var/cache/psdrx/board"))
SCRIPTS = TOP / "scripts" / "board"
OUT = TOP / "build" / "board-test"


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


def test_kernel_fragment_resolves():
    p = _run(["bash", SCRIPTS / "build_kernel.sh", "--check", CACHE / "kernel"], timeout=1800)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert "resolves with every option" in p.stdout, p.stdout[-2000:]


def test_device_tree_has_the_psdrx_uio_node():
    dtb = OUT / "check" / "board.dtb"
    tree = CACHE / "kernel" / "linux"
    if not (tree / "arch/arm/boot/dts/zynq-zc702.dts").is_file():
        _run(["bash", SCRIPTS / "build_kernel.sh", "--check", CACHE / "kernel"], timeout=1800)
    p = _run(["bash", SCRIPTS / "build_dtb.sh", tree, dtb])
    assert p.returncode == 0, p.stderr

    def get(node, prop, fmt="-tx"):
        r = _run(["fdtget", fmt, dtb, node, prop])
        assert r.returncode == 0, f"{node} {prop}: {r.stderr}"
        return r.stdout.split()

    node = get("/__symbols__", "psdrx", "-ts")[0]
    assert node == "/axi/psdrx@43c00000", node
    assert get(node, "compatible", "-ts") == ["generic-uio"]
    assert get(node, "reg") == ["43c00000", "10000"]
    assert get(node, "interrupts") == ["0", "1d", "4"]  # SPI 29 = IRQ_F2P[0], level high
    clkc = get("/__symbols__", "clkc", "-ts")[0]
    assert get(clkc, "fclk-enable") == ["1"]
    # the console and the root the qemu command line of board.sh names
    assert get("/aliases", "serial0", "-ts") == ["/axi/serial@e0001000"]
    assert get("/aliases", "mmc0", "-ts") == ["/axi/mmc@e0100000"]


def test_board_start_without_image_names_what_is_missing(tmp_path):
    p = _run(["bash", SCRIPTS / "board.sh", "start", tmp_path])
    assert p.returncode == 1
    assert f"{tmp_path}/kernel/zImage missing: run make board-image" in p.stderr, p.stderr
