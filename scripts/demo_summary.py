#!/usr/bin/env python3
"""Print the summary section of a generated report and where the full report is."""
import sys
from pathlib import Path


def main(argv):
    path = Path(argv[1])
    if not path.is_file():
        print(f"demo: report {path} was not produced", file=sys.stderr)
        return 1
    text = path.read_text()
    lines = text.splitlines()
    # The summary is the section headed '## Summary' (up to the next '## ').
    out, inside = [], False
    for line in lines:
        if line.startswith("## "):
            if inside:
                break
            inside = line.strip().lower() == "## summary"
        if inside:
            out.append(line)
    print("\n".join(out) if out else "\n".join(lines[:40]))
    print(f"\nFull report: {path} (plots beside it)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
