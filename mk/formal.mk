# Formal checks of the PL's bus and buffers (sim/formal/): yosys-smtbmc + z3 bounded model
# checks, k-induction and cover runs, ABC pdr proofs; each property set with mutants that must fail.
# Results and a summary table in build/formal/<set>/summary.md (and .json).

FORMAL := $(PY) sim/formal/formal.py

.PHONY: formal test-formal
formal: $(SETUP) ## all formal proofs, covers and mutants (slave, slave+regs, psdrx_regs, snapshot RAM, async FIFO) -> build/formal/full/
	nice -n 10 $(FORMAL) full --out $(BUILD)/formal

test-formal: $(SETUP) ## formal proofs of the async FIFO, psdrx_regs and slave+regs, bounded slave and snapshot checks, a subset of the mutants -> build/formal/quick/
	nice -n 10 $(FORMAL) quick --out $(BUILD)/formal
TEST_TARGETS += test-formal
