"""Bit-exact integer models of the psdrx RTL blocks (one module per HDL area).

tone   psdrx_tone_path: input clamp, CIC decimator, IIR band-pass bank, sliding sum of squares
       (its coefficient words come from the designer psdrx.design)
gold   psdrx_gold_path: front end, correlation, peak metrics (code family: psdrx.gold_codes)
adc    psdrx_test_source patterns (constant, ramp, PRBS, replay)

All functions take and return integer numpy arrays (int64) with time on axis 0; the cocotb
testbenches in sim/tb/ compare every RTL output word with them.
"""
