"""The register map's single source stays the truth: regenerating every artefact from
regs/psdrx.rdl must reproduce the committed files byte for byte, the generated Verilog must
be accepted by Icarus (-g2005), Verilator (-Wall) and yosys, and the C header must compile
as C11 for the host and the ARM target."""
import shutil
import subprocess
from pathlib import Path

import pytest

from psdrx import regs as R
from scripts.regmap import gen

ROOT = Path(__file__).resolve().parents[2]

SOC_V = ["hdl/soc/gen/psdrx_ctrl.v", "hdl/soc/gen/psdrx_regs.v", "hdl/soc/psdrx_axil_slave.v",
         "hdl/soc/psdrx_snap_ram.v"]


def test_generated_files_up_to_date():
    for rel, text in gen.generate().items():
        on_disk = (ROOT / rel).read_text()
        assert on_disk == text, f"{rel} differs from regs/psdrx.rdl: run `make regs` and commit"


def test_check_mode_detects_drift(tmp_path):
    files = gen.generate()
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    assert gen.main(["--out-dir", str(tmp_path), "--check"]) == 0
    (tmp_path / gen.OUT_H).write_text(files[gen.OUT_H].replace("0x50534452u", "0x0u"))
    assert gen.main(["--out-dir", str(tmp_path), "--check"]) == 1


def test_unsupported_rdl_rejected(tmp_path):
    bad = tmp_path / "bad.rdl"
    bad.write_text("addrmap bad { reg { field { sw = w; hw = r; } F[0:0]; } R0 @ 0; };")
    with pytest.raises(gen.RegmapError, match="sw=w"):
        gen.load(bad)


def test_map_basics():
    assert R.MAGIC == 0 and R.MAGIC_VALUE == 0x50534452
    assert R.BASE_ADDR == 0x43C00000 and R.MAP_SIZE == 0x10000
    assert R.offset("GOLD_CODE", 3) == R.GOLD_CODE + 3 * R.GOLD_CODE_STRIDE
    with pytest.raises(IndexError):
        R.offset("GOLD_CODE", R.GOLD_CODE_COUNT)
    names = set(R.REGISTERS)
    for need in ("MAGIC", "VERSION", "SCRATCH", "CAPS0", "CTRL", "STATUS", "IRQ_EN", "IRQ_STATUS",
                 "FLAGS", "TONE_WINDOW", "TONE_HOP", "TONE_COMMIT", "GOLD_CODE", "GOLD_APPLY",
                 "TSRC_CTRL", "TONE_RES_SEQ", "GOLD_RES_SEQ"):
        assert need in names, need
    # no two registers share an address
    seen = {}
    for name in R.REGISTERS:
        for idx, a in R.elements(name):
            assert a not in seen, f"{name}{idx} overlaps {seen[a]}"
            seen[a] = name


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog missing")
def test_verilog_icarus_2005(tmp_path):
    subprocess.run(["iverilog", "-g2005", "-Wall", "-o", str(tmp_path / "a.vvp"), "-s", "psdrx_ctrl"]
                   + [str(ROOT / s) for s in SOC_V], check=True)


def test_verilog_verilator_lint():
    subprocess.run(["verilator", "--lint-only", "-Wall", "--top-module", "psdrx_ctrl"]
                   + [str(ROOT / s) for s in SOC_V], check=True)


@pytest.mark.skipif(shutil.which("yosys") is None, reason="yosys missing")
def test_verilog_yosys(tmp_path):
    subprocess.run(["yosys", "-q", "-p", "read_verilog " + " ".join(str(ROOT / s) for s in SOC_V)
                    + "; hierarchy -check -top psdrx_ctrl; proc; check -assert"], check=True)


@pytest.mark.parametrize("cc", ["gcc", "arm-linux-gnueabihf-gcc"])
def test_c_header_compiles(cc, tmp_path):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} missing")
    src = tmp_path / "t.c"
    src.write_text('#include "psdrx_regs.h"\n'
                   '_Static_assert(PSDRX_MAGIC_VALUE == 0x50534452u, "magic");\n'
                   f'_Static_assert(PSDRX_GOLD_CODE_OFFSET(2) == 0x{R.offset("GOLD_CODE", 2):X}u, "arr");\n'
                   f'_Static_assert(PSDRX_GOLD_RES_SLOT_DET_OFFSET(1) == 0x{R.offset("GOLD_RES_SLOT_DET", 1):X}u, "ext");\n'
                   'int main(void) { return 0; }\n')
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-I", str(ROOT / "sw_arm" / "include"), "-c", str(src), "-o", str(tmp_path / "t.o")],
                   check=True)


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog missing")
def test_whole_top_icarus_2005(tmp_path):
    """The whole PL (psdrx_top and every block under it) is plain Verilog-2005 for Icarus."""
    srcs = sorted(str(p) for d in ("hdl/soc", "hdl/soc/gen", "hdl/adc", "hdl/tone", "hdl/gold", "hdl/common")
                  for p in (ROOT / d).glob("*.v"))
    subprocess.run(["iverilog", "-g2005", "-o", str(tmp_path / "top.vvp"), "-s", "psdrx_top"] + srcs,
                   check=True)
