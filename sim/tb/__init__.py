"""cocotb testbenches of the PL, one folder per HDL block, every one built and run on Icarus
and Verilator through tb.runner; shared testbench helpers in tb.common."""
