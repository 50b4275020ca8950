"""Integer model of the generated psdrx register block (psdrx_ctrl / psdrx_regs).

Built from `psdrx.regs.REGISTERS` (generated from regs/psdrx.rdl), it predicts, for every
AXI4-Lite access, the response and read data, and the value of every field output port of
psdrx_ctrl, the level interrupt, and the number of one-cycle pulses on every pulse port.

Units: addresses are byte offsets in the 64 KiB window, data are 32-bit unsigned ints,
strb is the 4-bit byte-lane mask. Flat array ports carry element i at bits [i*W +: W].
"""
from collections import Counter

from psdrx import regs as R

OKAY, SLVERR = 0, 2


class RegModel:
    """Register semantics of the generated register block (no timing).

    State: storage fields, hardware-input field values (set by the test with set_hwin),
    published result sets of the external areas (set_pub) and their read buffers.
    """

    def __init__(self):
        self.addr = {}        # byte offset -> (reg name, index tuple)
        self.store = {}       # (reg, idx, field) -> value
        self.hwin = {}        # (reg, idx, field) -> value
        self.pulses = Counter()   # pulse port name -> number of one-cycle pulses expected
        self.ext = {}         # area name -> dict(base, words, pub, buf)
        for name, reg in R.REGISTERS.items():
            for idx, a in R.elements(name):
                self.addr[a] = (name, idx)
                for f in reg["fields"]:
                    key = (name, idx, f["name"])
                    if f["kind"] == "store":
                        self.store[key] = 0 if f["access"] == "W1P" else f["reset"]
                    elif f["kind"] == "hwin":
                        self.hwin[key] = 0
            if reg["ext"] and reg["ext"] not in self.ext:
                base = getattr(R, reg["ext"] + "_BASE")
                words = getattr(R, reg["ext"] + "_SIZE") // 4
                self.ext[reg["ext"]] = dict(base=base, words=words, pub=[0] * words, buf=[0] * words)

    # ------------------------------------------------------------------ hardware side
    def set_hwin(self, reg, field, value, idx=()):
        """Value the hardware drives on a sw=r hw=w field (non-external)."""
        self.hwin[(reg, tuple(idx), field)] = value

    def hwset(self, reg, field, bits, idx=()):
        """A one-cycle pulse on <reg>_<field>_hwset with `bits` (sets those bits)."""
        key = (reg, tuple(idx), field)
        self.store[key] |= bits

    def set_pub(self, area, words):
        """The block publishes a new result set (list of 32-bit words, word 0 = SEQ)."""
        e = self.ext[area]
        assert len(words) == e["words"]
        e["pub"] = [int(w) & 0xFFFFFFFF for w in words]

    def clear(self, area):
        """<area>_clear: every set is forgotten; the area reads 0 until the next set."""
        e = self.ext[area]
        e["pub"] = [0] * e["words"]
        e["buf"] = [0] * e["words"]

    def ext_words(self, area):
        """Word indices (inside the area) of the mapped words of `area`, ascending."""
        e = self.ext[area]
        return sorted((a - e["base"]) // 4 for a, (n, _) in self.addr.items()
                      if R.REGISTERS[n]["ext"] == area)

    # ------------------------------------------------------------------ bus side
    def _ext_of(self, addr):
        for name, e in self.ext.items():
            if e["base"] <= addr < e["base"] + 4 * e["words"]:
                return name, e
        return None, None

    def write(self, addr, data, strb=0xF):
        """AXI write of `data` with byte strobes `strb`; returns OKAY or SLVERR."""
        addr &= 0xFFFC
        if addr not in self.addr:
            return SLVERR
        name, idx = self.addr[addr]
        reg = R.REGISTERS[name]
        bmask = sum(0xFF << (8 * b) for b in range(4) if strb >> b & 1)
        for f in reg["fields"]:
            if f["kind"] != "store":
                continue
            key = (name, idx, f["name"])
            fm = (1 << f["width"]) - 1
            wd = (data >> f["lsb"]) & fm
            wm = (bmask >> f["lsb"]) & fm
            if f["access"] == "W1P":
                if wd & wm:
                    self.pulses[self.port(name, f["name"])] += 1
            elif f["access"] == "W1C":
                self.store[key] &= ~(wd & wm) & fm
            else:
                self.store[key] = (self.store[key] & ~wm) | (wd & wm)
            if f["swmod"] and wm:
                self.pulses[self.port(name, f["name"]) + "_swmod"] += 1
        return OKAY

    def read(self, addr):
        """AXI read; returns (data, resp). Reading an area's SEQ latches its set."""
        addr &= 0xFFFC
        if addr not in self.addr:
            return 0, SLVERR
        name, idx = self.addr[addr]
        reg = R.REGISTERS[name]
        if reg["ext"]:
            e = self.ext[reg["ext"]]
            k = (addr - e["base"]) // 4
            if k == 0:
                e["buf"] = list(e["pub"])
                return e["pub"][0], OKAY
            return e["buf"][k], OKAY
        val = 0
        for f in reg["fields"]:
            key = (name, idx, f["name"])
            if f["kind"] == "const":
                v = f["reset"]
            elif f["kind"] == "hwin":
                v = self.hwin[key]
            elif f["access"] == "W1P":
                v = 0
            else:
                v = self.store[key]
            val |= v << f["lsb"]
        return val, OKAY

    # ------------------------------------------------------------------ expected ports
    @staticmethod
    def port(reg, field):
        return f"{reg.lower()}_{field.lower()}"

    def outputs(self):
        """Expected value of every level output field port: {port name: int}."""
        out = {}
        for name, reg in R.REGISTERS.items():
            if reg["ext"]:
                continue
            for f in reg["fields"]:
                if f["kind"] != "store" or f["access"] == "W1P":
                    continue
                v = 0
                for k, (idx, _) in enumerate(R.elements(name)):
                    v |= self.store[(name, idx, f["name"])] << (k * f["width"])
                out[self.port(name, f["name"])] = v
        return out

    def irq(self):
        """Level interrupt: |(IRQ_STATUS & IRQ_EN)."""
        st = sum(self.store[("IRQ_STATUS", (), f["name"])] << f["lsb"]
                 for f in R.REGISTERS["IRQ_STATUS"]["fields"])
        en = sum(self.store[("IRQ_EN", (), f["name"])] << f["lsb"]
                 for f in R.REGISTERS["IRQ_EN"]["fields"])
        return int(bool(st & en))

    def pulse_ports(self):
        """Names of every one-cycle pulse output port (W1P fields and swmod strobes)."""
        ports = []
        for name, reg in R.REGISTERS.items():
            if reg["ext"]:
                continue
            for f in reg["fields"]:
                if f["kind"] == "store" and f["access"] == "W1P":
                    ports.append(self.port(name, f["name"]))
                if f["kind"] == "store" and f["swmod"]:
                    ports.append(self.port(name, f["name"]) + "_swmod")
        return ports

    def hwin_ports(self):
        """{port name: (reg, field, width, n elements)} of every hardware-input field port."""
        ports = {}
        for name, reg in R.REGISTERS.items():
            if reg["ext"]:
                continue
            for f in reg["fields"]:
                if f["kind"] == "hwin":
                    ports[self.port(name, f["name"])] = (name, f["name"], f["width"],
                                                         len(R.elements(name)))
        return ports

    def hwin_flat(self, port):
        """Flat value of a hardware-input port as the model holds it."""
        name, field, width, _ = self.hwin_ports()[port]
        v = 0
        for k, (idx, _) in enumerate(R.elements(name)):
            v |= self.hwin[(name, idx, field)] << (k * width)
        return v

    def mapped_addresses(self):
        return sorted(self.addr)
