#!/usr/bin/env python3
"""FASM <-> configuration frames for 7-series parts, from Project X-Ray's database.

    xray_frames.py assemble --db DB --part xc7z010clg400-1 IN.fasm OUT.frames
    xray_frames.py dump     --db DB --part xc7z010clg400-1 BITS.txt OUT.fasm
    xray_frames.py check    --db DB --part xc7z010clg400-1 IN.fasm BITS.txt

DB is the database root (holding zynq7/, artix7/, ...); the family comes from part.yaml's
location. `assemble` writes the frames file that `xc7frames2bit --frm_file` reads (one line
per frame: address, then the frame's 101 words). `dump` turns `bitread -z -y -o BITS.txt`
output (one set bit per line) back into FASM features; `check` tells whether a bitstream
holds exactly the features of a FASM file.

The database format (Project X-Ray, docs/dev_database):
  <part-dir>/tilegrid.json   tile -> type, and per block type (CLB_IO_CLK, BLOCK_RAM) the
                             base frame address, frame count, word offset and word count;
                             optionally an alias to another tile type (start word offset,
                             site renames) whose segbits apply.
  segbits_<type>.db          "TYPE.FEATURE[idx] FF_BB ..." bits relative to the tile's
                             base frame (FF) and first word (BB = bit in the tile's words);
                             "!FF_BB" means the bit must be zero for the feature.
  segbits_<type>.block_ram.db  the same for the BLOCK_RAM block type.
  ppips_<type>.db            pseudo pips (always / default / hint): features without bits.
  <part>/required_features.fasm  features every design of the part carries.
  <part>/part.json, package_pins.csv  I/O banks, for the per-bank STEPDOWN feature.

Errors (unknown tile, unknown feature, conflicting bits, malformed FASM) name the FASM line
and exit with status 2.
"""

import argparse
import csv
import json
import os
import re
import sys

FRAME_WORDS = 101
WORD_BITS = 32
BLOCK_TYPES = ("CLB_IO_CLK", "BLOCK_RAM")


class XrayError(Exception):
    """A problem with the input or the database; the message names it."""


# ----------------------------------------------------------------------------- FASM
_FEATURE_RE = re.compile(r"^([A-Za-z0-9_.]+?)(?:\[(\d+)(?::(\d+))?\])?$")
_VALUE_RE = re.compile(r"^(\d+)'([bhdo])([0-9a-fA-F_]+)$")


def parse_fasm_line(text, where):
    """One FASM line -> list of (feature, address) with the bit set, or [] for none.

    `TILE.FEAT`, `TILE.FEAT[n]`, `TILE.FEAT[hi:lo] = W'bVALUE` (b/h/d/o) or a plain
    integer; `#` comments and `{ ... }` annotations are ignored.
    """
    line = text.split("#", 1)[0]
    if "{" in line:
        line = line.split("{", 1)[0]
    line = line.strip()
    if not line:
        return []
    if "=" in line:
        lhs, rhs = (s.strip() for s in line.split("=", 1))
    else:
        lhs, rhs = line, None
    m = _FEATURE_RE.match(lhs)
    if not m or "." not in m.group(1):
        raise XrayError(f"{where}: malformed FASM feature '{lhs}'")
    name = m.group(1)
    if m.group(2) is None:
        hi = lo = None
    elif m.group(3) is None:
        hi = lo = int(m.group(2))
    else:
        hi, lo = int(m.group(2)), int(m.group(3))
        if hi < lo:
            raise XrayError(f"{where}: bit range [{hi}:{lo}] is reversed in '{lhs}'")
    if rhs is None:
        value = 1
    else:
        v = _VALUE_RE.match(rhs.replace(" ", ""))
        try:
            if v:
                digits = v.group(3).replace("_", "")
                base = {"b": 2, "h": 16, "d": 10, "o": 8}[v.group(2)]
                value = int(digits, base)
                width = int(v.group(1))
                if value >> width:
                    raise XrayError(f"{where}: value '{rhs}' does not fit its width {width}")
            else:
                value = int(rhs, 0)
        except ValueError:
            raise XrayError(f"{where}: malformed FASM value '{rhs}'") from None
    if hi is None:
        if value not in (0, 1):
            raise XrayError(f"{where}: single-bit feature '{lhs}' given value {value}")
        return [(name, None)] if value else []
    width = hi - lo + 1
    if value >> width:
        raise XrayError(f"{where}: value {value:#x} wider than [{hi}:{lo}] in '{lhs}'")
    return [(name, lo + i) for i in range(width) if (value >> i) & 1]


def read_fasm(path):
    """FASM file -> list of (feature, address, 'file:line')."""
    out = []
    with open(path) as f:
        for n, text in enumerate(f, 1):
            where = f"{path}:{n}"
            for name, addr in parse_fasm_line(text, where):
                out.append((name, addr, where))
    return out


# ----------------------------------------------------------------------------- database
def _parse_bit(tok, where):
    clear = tok.startswith("!")
    if clear:
        tok = tok[1:]
    try:
        frame, bit = tok.split("_")
        return int(frame), int(bit), not clear
    except ValueError:
        raise XrayError(f"{where}: malformed segbit '{tok}'") from None


_INDEX_RE = re.compile(r"^(.*)\[(\d+)\]$")


class TileType:
    """segbits (per block type) and pseudo pips of one tile type."""

    def __init__(self, family_dir, name):
        self.name = name
        low = name.lower()
        self.segbits = {}
        for block, suffix in (("CLB_IO_CLK", ".db"), ("BLOCK_RAM", ".block_ram.db")):
            path = os.path.join(family_dir, f"segbits_{low}{suffix}")
            if os.path.isfile(path):
                self.segbits[block] = self._read_segbits(path)
        self.ppips = set()
        path = os.path.join(family_dir, f"ppips_{low}.db")
        if os.path.isfile(path):
            with open(path) as f:
                for line in f:
                    parts = line.split()
                    if parts:
                        self.ppips.add(parts[0])

    @staticmethod
    def _read_segbits(path):
        seg = {}
        with open(path) as f:
            for n, line in enumerate(f, 1):
                parts = line.split()
                if not parts:
                    continue
                where = f"{path}:{n}"
                name = parts[0]
                m = _INDEX_RE.match(name)
                if m:  # the database pads indices ("INIT[05]"): key by the number
                    name = f"{m.group(1)}[{int(m.group(2))}]"
                seg[name] = tuple(_parse_bit(t, where) for t in parts[1:])
        return seg

    def bit_index(self, block):
        """(frame offset, bit) -> features of `block` that set that bit."""
        cache = self.__dict__.setdefault("_index", {})
        idx = cache.get(block)
        if idx is None:
            idx = cache[block] = {}
            for fname, fbits in self.segbits.get(block, {}).items():
                for frame, bit, val in fbits:
                    if val:
                        idx.setdefault((frame, bit), []).append(fname)
        return idx

    def lookup(self, feature):
        """full feature name (TYPE.X or TYPE.X[i]) -> (block type, bits) or None."""
        for block, seg in self.segbits.items():
            bits = seg.get(feature)
            if bits is not None:
                return block, bits
        return None


class Database:
    def __init__(self, db_root, part):
        self.part = part
        part_dir = None
        for family in sorted(os.listdir(db_root)):
            cand = os.path.join(db_root, family, part)
            if os.path.isfile(os.path.join(cand, "part.yaml")):
                part_dir = cand
                self.family_dir = os.path.join(db_root, family)
                break
        if part_dir is None:
            raise XrayError(f"part '{part}' not found under {db_root}/*/{part}/part.yaml")
        self.part_dir = part_dir
        with open(os.path.join(part_dir, "part.json")) as f:
            self.part_json = json.load(f)
        # the tile grid belongs to the device (e.g. xc7z010), shared by its packages
        device = None
        for d in os.listdir(self.family_dir):
            if part.startswith(d) and os.path.isfile(os.path.join(self.family_dir, d, "tilegrid.json")):
                if device is None or len(d) > len(device):
                    device = d
        if device is None:
            raise XrayError(f"no tilegrid.json for part '{part}' in {self.family_dir}")
        with open(os.path.join(self.family_dir, device, "tilegrid.json")) as f:
            self.tilegrid = json.load(f)
        self._types = {}
        req = os.path.join(part_dir, "required_features.fasm")
        self.required_fasm = req if os.path.isfile(req) else None

    def tile_type(self, name):
        tt = self._types.get(name)
        if tt is None:
            tt = self._types[name] = TileType(self.family_dir, name)
        return tt

    def all_frames(self):
        """every configuration frame address of the device's tiles."""
        frames = set()
        for info in self.tilegrid.values():
            for b in info["bits"].values():
                base = int(b["baseaddr"], 16)
                frames.update(range(base, base + b["frames"]))
        return frames

    def tile_bits(self, tile, feature, addr):
        """(tile, 'FEAT' or 'X.Y', address|None) -> list of (frame, word, bit, value);
        [] for a pseudo pip. Raises XrayError naming what is unknown."""
        info = self.tilegrid.get(tile)
        if info is None:
            raise XrayError(f"unknown tile '{tile}'")
        ttype = info["type"]
        own = self.tile_type(ttype)
        if feature in own.ppips or f"{ttype}.{feature}" in own.ppips:
            return []
        # aliased tiles use another type's segbits, shifted by start_offset words
        alias = None
        for b in info["bits"].values():
            if "alias" in b:
                alias = b["alias"]
                break
        seg_type = own
        seg_feature = feature
        if alias is not None:
            seg_type = self.tile_type(alias["type"])
            parts = feature.split(".")
            if parts[0] in alias["sites"]:
                parts[0] = alias["sites"][parts[0]]
            seg_feature = ".".join(parts)
        prefix = seg_type.name
        names = []
        if addr is None:
            names = [f"{prefix}.{seg_feature}", f"{prefix}.{seg_feature}[0]"]
        else:
            names = [f"{prefix}.{seg_feature}[{addr}]"]
            if addr == 0:
                names.append(f"{prefix}.{seg_feature}")
        found = None
        for n in names:
            found = seg_type.lookup(n)
            if found is not None:
                break
        if found is None:
            shown = f"{feature}[{addr}]" if addr is not None else feature
            raise XrayError(f"feature '{tile}.{shown}' not in the database "
                            f"(tile type {ttype}{', alias of ' + prefix if alias else ''})")
        block, bits = found
        binfo = info["bits"].get(block)
        if binfo is None:
            raise XrayError(f"tile '{tile}' has no {block} frames for feature '{feature}'")
        base = int(binfo["baseaddr"], 16)
        offset = binfo["offset"] - (binfo["alias"]["start_offset"] if "alias" in binfo else 0)
        out = []
        for frame, bit, val in bits:
            wb = offset * WORD_BITS + bit
            out.append((base + frame, wb // WORD_BITS, wb % WORD_BITS, val))
        return out

    def bank_tiles(self):
        """I/O bank -> set of tiles (IOB tiles from package_pins.csv, HCLK_IOI3 per bank)."""
        banks = {}
        for bank, loc in self.part_json.get("iobanks", {}).items():
            banks.setdefault(str(bank), set()).add("HCLK_IOI3_" + loc)
        path = os.path.join(self.part_dir, "package_pins.csv")
        tile_bank = {}
        if os.path.isfile(path):
            with open(path) as f:
                for row in csv.DictReader(f):
                    banks.setdefault(str(row["bank"]), set()).add(row["tile"])
                    tile_bank[row["tile"]] = str(row["bank"])
        for bank, tiles in banks.items():
            for t in tiles:
                tile_bank.setdefault(t, bank)
        return banks, tile_bank


# ----------------------------------------------------------------------------- assemble
def assemble(db, features):
    """[(feature, addr, where)] -> dict frame -> list of 101 words.

    Adds the part's required features and, per I/O bank where a used IOB sets a STEPDOWN
    feature, the same feature on the bank's unused IOBs and its HCLK_IOI3 (as the
    hardware requires for a bank at 1.8 V and below)."""
    features = list(features)
    if db.required_fasm:
        features += read_fasm(db.required_fasm)
    banks, tile_bank = db.bank_tiles()
    used_sites = set()
    stepdown = {}
    for name, _addr, _where in features:
        parts = name.split(".", 2)
        if len(parts) == 3:
            tile, site, tag = parts
            if "IOB33" in tile:
                used_sites.add((tile, site))
            if "STEPDOWN" in tag and tile in tile_bank:
                stepdown.setdefault(tile_bank[tile], set()).add(tag)
    for bank, tags in sorted(stepdown.items()):
        for tile in sorted(banks.get(bank, ())):
            if "IOB33" in tile:
                info = db.tilegrid.get(tile, {})
                for site in info.get("sites", {}):
                    s = f"IOB_Y{int(site[-1]) % 2}"
                    if (tile, s) not in used_sites:
                        for tag in sorted(tags):
                            features.append((f"{tile}.{s}.{tag}", None, f"STEPDOWN of bank {bank}"))
            elif tile.startswith("HCLK_IOI3"):
                features.append((f"{tile}.STEPDOWN", None, f"STEPDOWN of bank {bank}"))

    bits = {}  # (frame, word, bit) -> (value, where)
    errors = []
    for name, addr, where in features:
        tile, _, feat = name.partition(".")
        try:
            tb = db.tile_bits(tile, feat, addr)
        except XrayError as e:
            errors.append(f"{where}: {e}")
            continue
        for frame, word, bit, val in tb:
            key = (frame, word, bit)
            prev = bits.get(key)
            if prev is not None and prev[0] != val:
                errors.append(f"{where}: '{name}' {'sets' if val else 'clears'} bit "
                              f"{frame:#010x} word {word} bit {bit}, which {prev[1]} "
                              f"{'clears' if val else 'sets'}")
                continue
            bits[key] = (val, where)
    if errors:
        shown = errors[:20]
        more = f"\n... and {len(errors) - 20} more" if len(errors) > 20 else ""
        raise XrayError("\n".join(shown) + more)
    frames = {a: [0] * FRAME_WORDS for a in db.all_frames()}
    for (frame, word, bit), (val, where) in bits.items():
        if word >= FRAME_WORDS:
            raise XrayError(f"{where}: word {word} beyond the frame's {FRAME_WORDS} words")
        if frame not in frames:
            raise XrayError(f"{where}: frame {frame:#010x} is not a frame of the device")
        if val:
            frames[frame][word] |= 1 << bit
    return frames


def write_frames(frames, path):
    with open(path, "w") as f:
        for addr in sorted(frames):
            f.write(f"0x{addr:08X} " + ",".join(f"0x{w:08X}" for w in frames[addr]) + "\n")


def read_frames(path):
    frames = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                addr, words = line.split()
                frames[int(addr, 16)] = [int(w, 16) for w in words.split(",")]
            except ValueError:
                raise XrayError(f"{path}:{n}: malformed frame line") from None
    return frames


def frames_to_bitset(frames):
    out = set()
    for a, ws in frames.items():
        for w, v in enumerate(ws):
            while v:
                low = v & -v
                out.add((a, w, low.bit_length() - 1))
                v ^= low
    return out


# ----------------------------------------------------------------------------- dump
_BIT_RE = re.compile(r"^bit_([0-9a-fA-F]{8})_(\d{3})_(\d{2})$")


def read_bitread(path):
    """`bitread -z -y -o` output -> set of (frame, word, bit)."""
    bits = set()
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("Frame") or line.startswith("#"):
                continue
            m = _BIT_RE.match(line)
            if not m:
                raise XrayError(f"{path}:{n}: not a bitread bit line: '{line[:60]}'")
            bits.add((int(m.group(1), 16), int(m.group(2)), int(m.group(3))))
    return bits


def dump(db, bits):
    """set of (frame, word, bit) -> (features, unexplained bits).

    A feature is reported when every bit it sets is set and every bit it needs clear is
    clear, it sets at least one bit, and its set bits are not a strict subset of another
    reported feature's in the same tile (the database's shared encodings)."""
    # tiles by frame, to find the tiles a set bit belongs to
    by_frame = {}
    for tile, info in db.tilegrid.items():
        for block, b in info["bits"].items():
            base = int(b["baseaddr"], 16)
            for fr in range(base, base + b["frames"]):
                by_frame.setdefault(fr, []).append((tile, block, b))
    local = {}  # (tile, block) -> set of (frame offset, bit in the segbits' word space)
    for frame, word, bit in bits:
        for tile, block, b in by_frame.get(frame, ()):
            if b["offset"] <= word < b["offset"] + b["words"]:
                start = b["alias"]["start_offset"] if "alias" in b else 0
                wb = (word - b["offset"] + start) * WORD_BITS + bit
                local.setdefault((tile, block), set()).add(
                    (frame - int(b["baseaddr"], 16), wb))
    found = set()
    covered = set()
    for tile in sorted({t for t, _ in local}):
        info = db.tilegrid[tile]
        blocks = info["bits"]
        alias = next((b["alias"] for b in blocks.values() if "alias" in b), None)
        seg_type = db.tile_type(alias["type"] if alias else info["type"])
        rev_sites = {v: k for k, v in alias["sites"].items()} if alias else {}
        matches = []
        for block, present in local_items(local, tile):
            binfo = blocks[block]
            seg = seg_type.segbits.get(block)
            if seg is None:
                continue
            index = seg_type.bit_index(block)
            cands = set()
            for rel in present:
                cands.update(index.get(rel, ()))
            base = int(binfo["baseaddr"], 16)
            start = binfo["alias"]["start_offset"] if "alias" in binfo else 0
            for fname in cands:
                ok = True
                setb = []
                for frame, bit, val in seg[fname]:
                    word = bit // WORD_BITS - start
                    if alias and not 0 <= word < binfo["words"]:
                        ok = False
                        break
                    if ((frame, bit) in present) != val:
                        ok = False
                        break
                    if val:
                        setb.append((base + frame, binfo["offset"] + word, bit % WORD_BITS))
                if ok and setb:
                    matches.append((fname, frozenset(setb)))
        for fname, sb in matches:
            if any(sb < other for _, other in matches):
                continue
            parts = fname.split(".")
            if alias and len(parts) > 1 and parts[1] in rev_sites:
                parts[1] = rev_sites[parts[1]]
            found.add(tile + "." + ".".join(parts[1:]))
            covered |= sb
    return found, bits - covered


def local_items(local, tile):
    for block in BLOCK_TYPES:
        present = local.get((tile, block))
        if present:
            yield block, present


def canonical(db, features):
    """[(feature, addr, where)] -> set of 'TILE.FEAT' / 'TILE.FEAT[i]' strings that set bits,
    named as the database names them."""
    out = set()
    for name, addr, where in features:
        tile, _, feat = name.partition(".")
        try:
            tb = db.tile_bits(tile, feat, addr)
        except XrayError as e:
            raise XrayError(f"{where}: {e}") from None
        if not any(v for *_x, v in tb):
            continue
        info = db.tilegrid[tile]
        ttype = info["type"]
        alias = next((b["alias"] for b in info["bits"].values() if "alias" in b), None)
        seg_type = db.tile_type(alias["type"] if alias else ttype)
        key = feat
        if alias:
            p = key.split(".")
            if p[0] in alias["sites"]:
                p[0] = alias["sites"][p[0]]
            key = ".".join(p)
        full = f"{seg_type.name}.{key}"
        if addr is not None and seg_type.lookup(f"{full}[{addr}]") is not None:
            out.add(f"{name}[{addr}]")
        elif addr is None and seg_type.lookup(full) is None:
            out.add(f"{name}[0]")
        else:
            out.add(name if addr in (None, 0) or seg_type.lookup(full) else f"{name}[{addr}]")
    return out


def feature_bits(db, f):
    """The (frame, word, bit, value) bits of the feature TILE.NAME or TILE.NAME[ADDR]; a name
    that ends in [N] but is one database entry as written is looked up whole."""
    tile, _, feat = f.partition(".")
    m = re.match(r"^(.*)\[(\d+)\]$", feat)
    name, addr = (m.group(1), int(m.group(2))) if m else (feat, None)
    try:
        return db.tile_bits(tile, name, addr)
    except XrayError:
        return db.tile_bits(tile, feat, None)


def check(db, fasm_path, bits_path):
    """-> list of problems (empty: the bitstream holds exactly the FASM's features)."""
    feats = read_fasm(fasm_path)
    if db.required_fasm:
        feats += read_fasm(db.required_fasm)
    want = canonical(db, feats)
    want_bits = frames_to_bitset(assemble(db, read_fasm(fasm_path)))
    have_bits = read_bitread(bits_path)
    found, unexplained = dump(db, have_bits)
    problems = []
    # a FASM feature is in the bitstream when its bits are (the dump may name a feature
    # whose set bits are a subset of another's by the larger one only)
    for f in sorted(want - found):
        tb = feature_bits(db, f)
        if not all(((fr, w, b) in have_bits) == v for fr, w, b, v in tb):
            problems.append(f"feature in the FASM, not in the bitstream: {f}")
    extra = found - want
    # a dumped feature outside the FASM is acceptable only if its bits are all bits that
    # the FASM's own features set (two database names for one encoding)
    for f in sorted(extra):
        tb = feature_bits(db, f)
        sb = {(fr, w, b) for fr, w, b, v in tb if v}
        if not sb <= want_bits:
            problems.append(f"feature in the bitstream, not in the FASM: {f}")
    for fr, w, b in sorted(unexplained):
        problems.append(f"bit set in the bitstream that no feature explains: "
                        f"frame {fr:#010x} word {w} bit {b}")
    if have_bits != want_bits:
        miss = len(want_bits - have_bits)
        more = len(have_bits - want_bits)
        problems.append(f"bitstream bits differ from the assembled frames: {miss} missing, {more} extra")
    return problems


# ----------------------------------------------------------------------------- CLI
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name, args in (("assemble", ("fasm", "frames")), ("dump", ("bits", "fasm")),
                       ("check", ("fasm", "bits"))):
        p = sub.add_parser(name)
        p.add_argument("--db", required=True, help="Project X-Ray database root")
        p.add_argument("--part", required=True, help="e.g. xc7z010clg400-1")
        for a in args:
            p.add_argument(a)
    a = ap.parse_args(argv)
    try:
        db = Database(a.db, a.part)
        if a.cmd == "assemble":
            write_frames(assemble(db, read_fasm(a.fasm)), a.frames)
        elif a.cmd == "dump":
            found, unexplained = dump(db, read_bitread(a.bits))
            with open(a.fasm, "w") as f:
                for feat in sorted(found):
                    f.write(feat + "\n")
            if unexplained:
                raise XrayError(f"{len(unexplained)} set bits match no database feature, "
                                f"first: {sorted(unexplained)[0]}")
        else:
            problems = check(db, a.fasm, a.bits)
            for p in problems[:50]:
                print(f"xray_frames check: {p}", file=sys.stderr)
            if problems:
                print(f"xray_frames check: {len(problems)} problems", file=sys.stderr)
                return 1
            print(f"xray_frames check: {a.bits} holds exactly the features of {a.fasm}")
    except XrayError as e:
        print(f"xray_frames {a.cmd}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"xray_frames {a.cmd}: error: {e.filename}: {e.strerror}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
