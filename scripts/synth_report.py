#!/usr/bin/env python3
"""Merge yosys `stat -json` outputs into build/synth/utilization.json plus a table.

Cell types of `synth_xilinx -family xc7` are mapped to xc7 resources: LUT1..6, LUT-RAM and
SRL primitives count as LUTs (RAM64M/RAM32M = 4, RAM*X1D = 2, RAM128X1D = 4), FD* as FF,
DSP48E1 as DSP, RAMB36E1 as 1 BRAM36 and RAMB18E1 as 0.5.
"""
import json
import sys
from pathlib import Path

XC7Z010 = {"LUT": 17600, "FF": 35200, "DSP": 80, "BRAM36": 60}

LUT_WEIGHT = {
    "LUT1": 1, "LUT2": 1, "LUT3": 1, "LUT4": 1, "LUT5": 1, "LUT6": 1, "LUT6_2": 1,
    "SRL16E": 1, "SRLC16E": 1, "SRLC32E": 1,
    "RAM32X1S": 1, "RAM64X1S": 1, "RAM128X1S": 2, "RAM256X1S": 4,
    "RAM32X1D": 2, "RAM64X1D": 2, "RAM128X1D": 4,
    "RAM32M": 4, "RAM64M": 4,
}
FF_TYPES = {"FDRE", "FDSE", "FDCE", "FDPE", "FDRE_1", "FDSE_1", "FDCE_1", "FDPE_1", "LDCE", "LDPE"}
BRAM_WEIGHT = {"RAMB36E1": 1.0, "RAMB18E1": 0.5}


def cells_of(stat: dict) -> dict:
    if "design" in stat and "num_cells_by_type" in stat["design"]:
        return stat["design"]["num_cells_by_type"]
    mods = stat.get("modules", {})
    if len(mods) == 1:
        return next(iter(mods.values())).get("num_cells_by_type", {})
    raise ValueError("no flat design statistics in yosys output")


def utilization(cells: dict) -> dict:
    use = {"LUT": 0, "FF": 0, "DSP": 0, "BRAM36": 0.0}
    for name, n in cells.items():
        name = name.lstrip("\\$")
        if name in LUT_WEIGHT:
            use["LUT"] += LUT_WEIGHT[name] * n
        elif name in FF_TYPES:
            use["FF"] += n
        elif name.startswith("DSP48"):
            use["DSP"] += n
        elif name in BRAM_WEIGHT:
            use["BRAM36"] += BRAM_WEIGHT[name] * n
    return use


def main(argv):
    out_dir = Path(argv[1] if len(argv) > 1 else "build/synth")
    stats = sorted(out_dir.glob("*.stat.json"))
    if not stats:
        print(f"synth_report: no *.stat.json in {out_dir}", file=sys.stderr)
        return 1
    report = {}
    for path in stats:
        name = path.name[: -len(".stat.json")]
        report[name] = utilization(cells_of(json.loads(path.read_text())))
    (out_dir / "utilization.json").write_text(json.dumps(report, indent=2) + "\n")
    lines = ["| block | LUT | FF | DSP48E1 | RAMB36 |", "|---|---:|---:|---:|---:|"]
    for name, u in report.items():
        pct = {k: 100.0 * u[k] / XC7Z010[k] for k in XC7Z010}
        lines.append(
            f"| {name} | {u['LUT']} ({pct['LUT']:.1f} %) | {u['FF']} ({pct['FF']:.1f} %) | "
            f"{u['DSP']} ({pct['DSP']:.1f} %) | {u['BRAM36']:g} ({pct['BRAM36']:.1f} %) |"
        )
    lines.append(f"\nPercentages of the xc7z010: {XC7Z010}")
    table = "\n".join(lines)
    (out_dir / "utilization.md").write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
