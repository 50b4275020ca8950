"""Board-build artefacts of the SoC: XDC <-> psdrx_top ports (both ways), the device-tree
overlay compiled with dtc, the Vivado TCL run under tclsh with every Vivado command
recorded (versionless IP, MicroZed PS7 settings, module reference, address, timing gate,
bitstream / XSA / bootgen), and `make bitstream` failing cleanly without Vivado."""
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOP_V = ROOT / "hdl" / "soc" / "psdrx_top.v"
XDC = ROOT / "constraints" / "psdrx_microzed.xdc"
DTS = ROOT / "dts" / "psdrx-overlay.dts"
TCL = ROOT / "scripts" / "vivado" / "build.tcl"
INTERNAL = re.compile(r"^(clk|rst|irq|s_axil_\w+)$")


def top_ports():
    """{name: (direction, msb, lsb or None)} of psdrx_top with its default parameters."""
    text = TOP_V.read_text()
    params = {m.group(1): m.group(2) for m in re.finditer(r"parameter\s+(\w+)\s*=\s*([^,\n)]+)", text)}
    header = text[text.index("module psdrx_top"):text.index(");", text.index(")\n(") )]
    ports = {}
    for m in re.finditer(r"^\s*(input|output)\s+wire\s*(\[[^\]]+\])?\s*(\w+)", header, re.M):
        d, rng, name = m.groups()
        if rng:
            msb_expr, lsb_expr = rng[1:-1].split(":")
            env = {k: eval(v, {}, {}) for k, v in params.items()}
            ports[name] = (d, eval(msb_expr, {}, env), eval(lsb_expr, {}, env))
        else:
            ports[name] = (d, None, None)
    return ports


def board_bits():
    out = set()
    for name, (_, msb, lsb) in top_ports().items():
        if INTERNAL.match(name):
            continue
        if msb is None:
            out.add(name)
        else:
            out.update(f"{name}[{i}]" for i in range(lsb, msb + 1))
    return out


def xdc_pins():
    """[(port bit, ball, comment)] of every PACKAGE_PIN line."""
    rows = []
    for line in XDC.read_text().splitlines():
        m = re.match(r"\s*set_property\s+PACKAGE_PIN\s+(\w+)\s+\[get_ports\s+\{?([\w\[\]]+)\}?\]\s*;?#?\s*(.*)", line)
        if m:
            rows.append((m.group(2), m.group(1), m.group(3)))
    return rows


def test_top_has_board_ports():
    bits = board_bits()
    assert "adc_clk0_out" in bits and "adc_clk1_out" in bits
    assert "adc_data[47]" in bits and "adc_otr[3]" in bits


def test_xdc_ports_match_top_both_ways():
    bits = board_bits()
    rows = xdc_pins()
    named = [r[0] for r in rows]
    assert len(named) == len(set(named)), "a port bit has two PACKAGE_PIN lines"
    missing = sorted(bits - set(named))
    extra = sorted(set(named) - bits)
    assert not missing, f"psdrx_top ports without a pin: {missing}"
    assert not extra, f"XDC ports that psdrx_top does not have: {extra}"
    # every other get_ports pattern in the XDC matches some top-level port
    names = {n for n in top_ports()}
    for pat in re.findall(r"get_ports\s+\{?([^}\]]+)\}?\]", XDC.read_text()):
        pat = pat.replace("{", " ")
        for item in pat.split():
            base = item.split("[")[0]
            assert base in names, f"XDC refers to unknown port {item}"


def test_xdc_balls_and_comments():
    rows = xdc_pins()
    balls = [r[1] for r in rows]
    assert len(balls) == len(set(balls)), "two ports on one ball"
    assert "U13" not in balls, "U13 is PUDC_B on the MicroZed JX1"
    for port, ball, comment in rows:
        m = re.search(r"(JX[12]_\w+)\s+ball\s+(\w+)", comment)
        assert m, f"{port}: comment must name the JX net and the ball"
        assert m.group(2) == ball, f"{port}: comment ball {m.group(2)} != {ball}"
    text = XDC.read_text()
    assert "IOSTANDARD" in text and "create_generated_clock -name adc_clk" in text
    assert "set_input_delay -clock adc_clk -max" in text and "set_input_delay -clock adc_clk -min" in text
    assert "set_max_delay -datapath_only" in text


@pytest.mark.skipif(shutil.which("dtc") is None, reason="dtc missing")
def test_overlay_compiles(tmp_path):
    dtbo = tmp_path / "psdrx-overlay.dtbo"
    subprocess.run(["dtc", "-@", "-I", "dts", "-O", "dtb", "-o", str(dtbo), str(DTS)], check=True,
                   capture_output=True)
    back = subprocess.run(["dtc", "-I", "dtb", "-O", "dts", str(dtbo)], check=True,
                          capture_output=True, text=True).stdout
    assert 'compatible = "generic-uio"' in back
    assert re.search(r"reg = <0x43c00000 0x(0000)?10000>", back)
    assert re.search(r"interrupts = <0x0+ 0x0*1d 0x0*4>", back), "IRQ_F2P[0] is <0 29 4>"
    assert 'firmware-name = "psdrx.bit.bin"' in back
    assert "intc" in back and "fpga_full" in back and "amba" in back   # overlay fixups


def test_bitstream_without_vivado_fails_cleanly(tmp_path):
    env = dict(os.environ)
    env["PATH"] = ":".join(p for p in env.get("PATH", "").split(":")
                           if not (Path(p) / "vivado").exists())
    r = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "bitstream"], env=env,
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "vivado" in r.stderr.lower() and "not on path" in r.stderr.lower(), r.stderr


# ------------------------------------------------------------------ Vivado TCL under tclsh
HARNESS = r"""
set ::calls {}
set ::slack_setup %(setup)s
set ::slack_hold %(hold)s
array set ::pins {%(pins)s}
proc record {args} { lappend ::calls $args }
proc stub {cmd args} {
    switch -- $cmd {
        get_property {
            set prop [lindex $args 0]
            set obj [lindex $args 1]
            if {$prop eq "SLACK"} {
                if {[string match *-hold* $obj]} { return $::slack_hold }
                return $::slack_setup
            }
            if {[info exists ::pins($obj)]} {
                lassign $::pins($obj) dir left right
                switch -- $prop { NAME { return [lindex [split $obj /] end] } DIR { return $dir }
                                  LEFT { return $left } RIGHT { return $right } }
            }
            return ""
        }
        get_timing_paths { return "path $args" }
        get_bd_pins {
            if {[lindex $args 0] eq "-of_objects"} { return [lsort [array names ::pins]] }
            return [lindex $args end]
        }
        get_bd_intf_pins - get_bd_addr_segs - get_bd_addr_spaces - get_bd_cells { return [lindex $args end] }
        create_bd_cell - create_bd_port { return [lindex $args end] }
        get_files { return system.bd }
        make_wrapper { return system_wrapper.v }
        default { return "" }
    }
}
proc unknown {cmd args} { record $cmd {*}$args; return [stub $cmd {*}$args] }
rename exec _real_exec
proc exec {args} { record exec {*}$args; return "" }
set argv [list %(repo)s 7010 %(out)s]
set argc 3
set rc [catch {source %(tcl)s} msg]
set fh [open %(log)s w]
foreach c $::calls { puts $fh $c }
close $fh
if {$rc} { puts stderr "ERROR: $msg"; exit 3 }
exit 0
"""


def run_tcl(tmp_path, setup="0.250", hold="0.031"):
    if shutil.which("tclsh") is None:
        pytest.skip("tclsh missing")
    pins = []
    for name, (d, msb, lsb) in top_ports().items():
        dd = "I" if d == "input" else "O"
        left = "{}" if msb is None else str(msb)
        right = "{}" if lsb is None else str(lsb)
        pins.append(f"psdrx/{name} {{{dd} {left} {right}}}")
    log = tmp_path / "calls.txt"
    script = tmp_path / "harness.tcl"
    script.write_text(HARNESS % dict(setup=setup, hold=hold, pins=" ".join(pins), repo=ROOT,
                                     out=tmp_path / "out", tcl=TCL, log=log))
    r = subprocess.run(["tclsh", str(script)], capture_output=True, text=True)
    calls = log.read_text().splitlines() if log.exists() else []
    return r, calls


def test_vivado_tcl_flow(tmp_path):
    r, calls = run_tcl(tmp_path)
    assert r.returncode == 0, r.stderr
    text = "\n".join(calls)
    # versionless IP names everywhere
    vlnvs = re.findall(r"-vlnv (\S+)", text)
    assert vlnvs and all(v.count(":") == 2 for v in vlnvs), vlnvs
    assert "xilinx.com:ip:processing_system7" in vlnvs
    ps7 = next(c for c in calls if c.startswith("set_property -dict") and c.endswith(" ps7"))
    for key, val in [("PCW_UIPARAM_DDR_PARTNO", "{MT41K256M16 RE-125}"),
                     ("PCW_CRYSTAL_PERIPHERAL_FREQMHZ", "33.333333"),
                     ("PCW_FPGA0_PERIPHERAL_FREQMHZ", "100"), ("PCW_USE_M_AXI_GP0", "1"),
                     ("PCW_USE_FABRIC_INTERRUPT", "1"), ("PCW_IRQ_F2P_INTR", "1"),
                     ("PCW_UART1_UART1_IO", "{MIO 48 .. 49}"), ("PCW_SD0_PERIPHERAL_ENABLE", "1"),
                     ("PCW_USB0_PERIPHERAL_ENABLE", "1"), ("PCW_ENET0_PERIPHERAL_ENABLE", "1")]:
        assert f"CONFIG.{key} {val}" in ps7, f"PS7 {key} != {val}"
    assert "apply_board_preset \"0\"" in text or 'apply_board_preset "0"' in text
    assert "create_bd_cell -type module -reference psdrx_top psdrx" in text
    assert re.search(r"assign_bd_address .*-offset 0x43C00000 -range 64K", text)
    assert "connect_bd_net psdrx/irq ps7/IRQ_F2P" in text
    assert "create_bd_port -dir I -from 47 -to 0 adc_data" in text
    assert "create_bd_port -dir O adc_clk0_out" in text
    assert "set_property verilog_define PSDRX_XILINX" in text
    assert "synth_design -top system_wrapper -part xc7z010clg400-1 -verilog_define PSDRX_XILINX" in text
    assert "create_project -force psdrx_bd" in text and "-part xc7z010clg400-1" in text
    steps = ["synth_design", "opt_design", "place_design", "route_design", "get_timing_paths",
             "write_bitstream", "write_hw_platform", "exec bootgen"]
    idx = [next(i for i, c in enumerate(calls) if c.startswith(s)) for s in steps]
    assert idx == sorted(idx), f"flow out of order: {list(zip(steps, idx))}"
    boot = next(c for c in calls if c.startswith("exec bootgen"))
    assert "-arch zynq" in boot and "-process_bitstream bin" in boot
    assert (tmp_path / "out" / "psdrx.bif").read_text().strip().startswith("all:")


@pytest.mark.parametrize("setup,hold", [("-0.120", "0.050"), ("0.300", "-0.010")])
def test_vivado_tcl_fails_on_timing(tmp_path, setup, hold):
    r, calls = run_tcl(tmp_path, setup, hold)
    assert r.returncode != 0 and "timing violated" in r.stderr, r.stderr
    assert not any(c.startswith("write_bitstream") for c in calls)


def test_vivado_tcl_rejects_bad_variant(tmp_path):
    if shutil.which("tclsh") is None:
        pytest.skip("tclsh missing")
    script = tmp_path / "h.tcl"
    script.write_text(f"proc unknown args {{}}\nset argv [list {ROOT} 7030 {tmp_path}]\nsource {TCL}\n")
    r = subprocess.run(["tclsh", str(script)], capture_output=True, text=True)
    assert r.returncode == 2 and "7010 or 7020" in r.stderr
