"""Unit tests of the open flow's own tools (scripts/openflow): FASM -> frames assembler and
its read-back check, .bit -> .bit.bin, board XDC -> nextpnr XDC. A small database in the
Project X-Ray format is written per test; the real flow runs in `make test-open`."""

import json
import struct

import pytest

from scripts.openflow import bitbin, xdc_open
from scripts.openflow import xray_frames as xf

PART = "xc7ztest-1"


@pytest.fixture
def db(tmp_path):
    fam = tmp_path / "zynq7"
    (fam / PART).mkdir(parents=True)
    (fam / PART / "part.yaml").write_text("")
    (fam / PART / "part.json").write_text(json.dumps({"iobanks": {}}))
    (fam / "xc7ztest").mkdir()
    grid = {
        "CLBLM_L_X0Y0": {"type": "CLBLM_L", "sites": {}, "bits": {
            "CLB_IO_CLK": {"baseaddr": "0x00400000", "frames": 4, "offset": 2, "words": 2}}},
        # an aliased tile: CLBLM_L's segbits, two words lower, site renamed
        "CLBLM_S_X0Y1": {"type": "CLBLM_S", "sites": {}, "bits": {
            "CLB_IO_CLK": {"baseaddr": "0x00400000", "frames": 4, "offset": 6, "words": 2,
                           "alias": {"type": "CLBLM_L", "start_offset": 2,
                                     "sites": {"SLICE_Y0": "SLICEL_X1"}}}}},
        "INT_L_X0Y0": {"type": "INT_L", "sites": {}, "bits": {}},
    }
    (fam / "xc7ztest" / "tilegrid.json").write_text(json.dumps(grid))
    (fam / "segbits_clblm_l.db").write_text(
        "CLBLM_L.SLICEL_X1.ALUT.INIT[00] 00_00\n"
        "CLBLM_L.SLICEL_X1.ALUT.INIT[01] 01_05\n"
        "CLBLM_L.SLICEL_X1.ALUT.INIT[02] 01_37\n"
        "CLBLM_L.SLICEL_X1.ALUT.INIT[03] 01_69\n"
        "CLBLM_L.FEAT_A 02_03 !02_04\n"
        "CLBLM_L.FEAT_B 02_04\n")
    (fam / "ppips_clblm_l.db").write_text("CLBLM_L.PIP.X always\n")
    (fam / "tile_type_CLBLM_L.json").write_text("{}")
    return xf.Database(str(tmp_path), PART)


def fasm(tmp_path, text):
    p = tmp_path / "t.fasm"
    p.write_text(text)
    return xf.read_fasm(str(p))


def set_bits(frames):
    return xf.frames_to_bitset(frames)


def test_assemble_places_bits_by_tile_base_and_offset(db, tmp_path):
    fr = xf.assemble(db, fasm(tmp_path, "CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[2:0] = 3'b011\n"))
    # word offset 2 -> bit 00 in word 2, bit 05 of frame +1 in word 2
    assert set_bits(fr) == {(0x00400000, 2, 0), (0x00400001, 2, 5)}
    assert sorted(fr) == [0x00400000 + i for i in range(4)]
    assert all(len(w) == xf.FRAME_WORDS for w in fr.values())


def test_assemble_alias_tile_uses_aliased_segbits_shifted(db, tmp_path):
    fr = xf.assemble(db, fasm(tmp_path, "CLBLM_S_X0Y1.SLICE_Y0.ALUT.INIT[3] = 1'b1\n"))
    # offset 6 - start_offset 2 = 4 words: bit 69 -> word 6, bit 5
    assert set_bits(fr) == {(0x00400001, 6, 5)}
    found, unexplained = xf.dump(db, set_bits(fr))
    assert "CLBLM_S_X0Y1.SLICE_Y0.ALUT.INIT[3]" in found and not unexplained


def test_pseudo_pip_sets_no_bit(db, tmp_path):
    assert set_bits(xf.assemble(db, fasm(tmp_path, "CLBLM_L_X0Y0.PIP.X\n"))) == set()


def test_unknown_feature_is_named(db, tmp_path):
    with pytest.raises(xf.XrayError, match=r"t.fasm:2: feature 'CLBLM_L_X0Y0.NOPE' not in"):
        xf.assemble(db, fasm(tmp_path, "# c\nCLBLM_L_X0Y0.NOPE\n"))
    with pytest.raises(xf.XrayError, match=r"unknown tile 'CLBLM_L_X9Y9'"):
        xf.assemble(db, fasm(tmp_path, "CLBLM_L_X9Y9.FEAT_A\n"))


def test_conflicting_bits_are_an_error(db, tmp_path):
    with pytest.raises(xf.XrayError, match=r"FEAT_B' sets bit"):
        xf.assemble(db, fasm(tmp_path, "CLBLM_L_X0Y0.FEAT_A\nCLBLM_L_X0Y0.FEAT_B\n"))


@pytest.mark.parametrize("line, msg", [
    ("CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[1:0] = 3'b111", "wider than"),
    ("CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[0:1] = 1'b1", "reversed"),
    ("CLBLM_L_X0Y0.FEAT_A = 2", "single-bit"),
    ("CLBLM_L_X0Y0.FEAT_A = 1'bz", "malformed FASM value"),
    ("NOTILE", "malformed FASM feature"),
])
def test_malformed_fasm_is_named(tmp_path, line, msg):
    with pytest.raises(xf.XrayError, match=msg):
        fasm(tmp_path, line + "\n")


def test_fasm_annotations_comments_and_zero_values(tmp_path):
    got = fasm(tmp_path, "A.B { x = \"y\" } # c\nA.C = 1'b0\nA.D[3:0] = 4'ha\n")
    assert [(n, a) for n, a, _w in got] == [("A.B", None), ("A.D", 1), ("A.D", 3)]


def bitread_text(bits):
    return "".join(f"bit_{f:08x}_{w:03d}_{b:02d}\n" for f, w, b in sorted(bits))


def test_check_round_trip_and_its_failures(db, tmp_path):
    src = "CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[2:0] = 3'b101\nCLBLM_L_X0Y0.FEAT_A\n"
    f = tmp_path / "d.fasm"
    f.write_text(src)
    bits = set_bits(xf.assemble(db, xf.read_fasm(str(f))))
    b = tmp_path / "d.bits"
    b.write_text(bitread_text(bits))
    assert xf.check(db, str(f), str(b)) == []
    found, unexplained = xf.dump(db, bits)
    assert found == {"CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[0]", "CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[2]",
                     "CLBLM_L_X0Y0.FEAT_A"} and not unexplained
    # a bit missing from the bitstream
    b.write_text(bitread_text(bits - {(0x00400000, 2, 0)}))
    assert any("not in the bitstream: CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[0]" in p
               for p in xf.check(db, str(f), str(b)))
    # an extra feature, and a stray bit no feature explains
    b.write_text(bitread_text(bits | {(0x00400001, 2, 5), (0x00400003, 3, 31)}))
    probs = xf.check(db, str(f), str(b))
    assert any("not in the FASM: CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[1]" in p for p in probs)
    assert any("no feature explains: frame 0x00400003 word 3 bit 31" in p for p in probs)


def test_frames_file_format(db, tmp_path):
    fr = xf.assemble(db, fasm(tmp_path, "CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[0] = 1'b1\n"))
    out = tmp_path / "t.frames"
    xf.write_frames(fr, str(out))
    first = out.read_text().splitlines()[0].split()
    assert first[0] == "0x00400000"
    words = first[1].split(",")
    assert len(words) == 101 and words[2] == "0x00000001"
    assert xf.read_frames(str(out)) == fr


def make_bit(data, part="xc7z010clg400-1"):
    def field(k, s):
        b = s.encode() + b"\x00"
        return k.encode() + struct.pack(">H", len(b)) + b
    head = b"\x00\x09" + b"\x0f\xf0" * 4 + b"\x00" + b"\x00\x01"
    head += field("a", "t;x") + field("b", part) + field("c", "2026/01/01") + field("d", "00:00:00")
    return head + b"e" + struct.pack(">I", len(data)) + data


def test_bitbin_strips_header_and_swaps_words(tmp_path):
    data = b"\xff\xff\xff\xff" * 2 + b"\x00\x00\x00\xbb\x11\x22\x00\x44" + b"\xaa\x99\x55\x66" + b"\x30\x00\x80\x01"
    bit = tmp_path / "t.bit"
    bit.write_bytes(make_bit(data))
    out = tmp_path / "t.bit.bin"
    assert bitbin.main([str(bit), str(out)]) == 0
    got = out.read_bytes()
    assert len(got) == len(data)
    assert got[8:16] == b"\xbb\x00\x00\x00\x44\x00\x22\x11" and got[16:20] == b"\x66\x55\x99\xaa"
    assert bitbin.swap32(got) == data


@pytest.mark.parametrize("blob, msg", [
    (b"\x00\x08" + b"\x00" * 20, "does not start with 00 09"),
    (make_bit(b"\xaa\x99\x55\x66\x00"), "not whole 32-bit words"),
    (make_bit(b"\x00" * 8), "no sync word"),
    (make_bit(b"\xaa\x99\x55\x66")[:-2], "truncated"),
])
def test_bitbin_refuses_bad_input(tmp_path, capsys, blob, msg):
    bit = tmp_path / "bad.bit"
    bit.write_bytes(blob)
    assert bitbin.main([str(bit), str(tmp_path / "o")]) == 2
    assert msg in capsys.readouterr().err


def test_xdc_expands_variables_and_patterns(tmp_path):
    board = tmp_path / "b.xdc"
    board.write_text(
        "set_property PACKAGE_PIN N18 [get_ports clk_out] ;# c\n"
        "set_property PACKAGE_PIN T11 [get_ports {d[0]}]\n"
        "set_property PACKAGE_PIN T10 [get_ports {d[1]}]\n"
        "set STD LVCMOS33\n"
        "set_property IOSTANDARD $STD [get_ports {clk_out d[*]}]\n"
        "set_input_delay -clock c -max 1 [get_ports {d[*]}]\n")
    lines, skipped = xdc_open.convert(str(board), ["clk_out", "d[0]", "d[1]"])
    assert "set_property IOSTANDARD LVCMOS33 [get_ports {d[1]}]" in lines
    assert "set_property IOSTANDARD LVCMOS33 [get_ports {clk_out}]" in lines
    assert len(lines) == 6 and len(skipped) == 1 and "set_input_delay" in skipped[0]
    with pytest.raises(xdc_open.XdcError, match="no PACKAGE_PIN for port.*e"):
        xdc_open.convert(str(board), ["clk_out", "d[0]", "d[1]", "e"])
    board.write_text("set_property PACKAGE_PIN N18 [get_ports {q[*]}]\n")
    with pytest.raises(xdc_open.XdcError, match=r"b.xdc:1: get_ports pattern 'q\[\*\]' matches no port"):
        xdc_open.convert(str(board), ["clk_out"])


def test_timing_report_passes_and_fails(tmp_path):
    from scripts.openflow import timing_report
    stat = {"design": {"num_cells_by_type": {"LUT6": 10, "FDRE": 5, "DSP48E1": 1,
                                             "RAMB36E1": 2, "RAMB18E1": 1}}}
    (tmp_path / "stat.json").write_text(json.dumps(stat))
    (tmp_path / "tools.json").write_text(json.dumps({"nextpnr": "x"}))
    lut = "64'b" + "0" * 63 + "1"
    (tmp_path / "d.fasm").write_text(
        f"CLBLM_L_X0Y0.SLICEL_X1.ALUT.INIT[63:0] = {lut}\n"
        f"CLBLM_L_X0Y0.SLICEL_X1.BLUT.INIT[63:0] = {lut}\n"
        f"CLBLM_L_X0Y0.SLICEL_X1.CLUT.INIT[63:0] = 64'b{'0' * 64}\n")

    def run(fmax, luts_used=4, dsp=1):
        rep = {"fmax": fmax, "critical_paths": [{"from": "posedge clk", "to": "posedge clk", "path": [
                   {"type": "clk-to-q", "delay": 0.5, "from": {"cell": "a", "port": "Q"}, "to": {"cell": "a", "port": "Q"}},
                   {"type": "routing", "delay": 1.0, "net": "n", "from": {"cell": "a", "port": "Q"}, "to": {"cell": "b", "port": "D"}}]}],
               "utilization": {"SLICE_LUTX": {"used": luts_used}, "SLICE_FFX": {"used": 5},
                               "DSP48E1_DSP48E1": {"used": dsp}, "RAMB36E1_RAMB36E1": {"used": 2},
                               "RAMB18E1_RAMB18E1": {"used": 1}}}
        (tmp_path / "r.json").write_text(json.dumps(rep))
        rc = timing_report.main([str(tmp_path / n) for n in ("r.json", "d.fasm", "stat.json", "tools.json")]
                                + [str(tmp_path)])
        return rc, json.loads((tmp_path / "timing.json").read_text())

    rc, rep = run({"clk": {"achieved": 120.0, "constraint": 100.0}})
    assert rc == 0 and rep["pass"]
    assert rep["fmax_mhz"]["clk"] == {"achieved": 120.0, "constraint": 100.0}
    assert rep["margin_pct"]["clk"] == 20.0
    assert rep["utilization"] == {"LUT": 2, "FF": 5, "DSP48E1": 1, "RAMB36E1": 2, "RAMB18E1": 1}
    assert rep["yosys_estimate"]["LUT"] == 10 and rep["critical_path"][0]["delay_ns"] == 1.5
    assert "not sign-off" in rep["note"]
    rc, rep = run({"clk": {"achieved": 99.9, "constraint": 100.0}})
    assert rc == 1 and "clock clk: 99.90 MHz < 100.00 MHz" in rep["failures"][0]
    rc, rep = run({"clk": {"achieved": 120.0, "constraint": 100.0}}, dsp=41)
    assert rc == 1 and "DSP48E1 51.2 %" in rep["failures"][0]
    rc, rep = run({})
    assert rc == 1 and "no constrained clock" in rep["failures"][0]
