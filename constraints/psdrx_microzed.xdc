# psdrx pin and timing constraints for the Avnet MicroZed 7010 / 7020 (CLG400), used by
# scripts/vivado/build.tcl. Every psdrx_top board port is constrained here and every port
# named here exists on psdrx_top (checked by sim/tests/test_soc_build.py).
#
# ADC: two AD9238-class dual 12-bit parallel-CMOS ADCs (docs/adc.md), 10 MS/s. The PL makes
# the 10 MHz sample clock (psdrx_adc_clkgen: FCLK_CLK0 / 10, BUFG) and forwards it to each
# ADC through an ODDR; data are captured in IOB registers on the next rising adc_clk edge.
#   ADC0: ch0 = X1 (bus A), ch1 = X2 (bus B) + adc_clk0_out on JX1 = bank 34
#   ADC1: ch2 = Y1 (bus A), ch3 = Y2 (bus B) + adc_clk1_out on JX2 = bank 35
# JX1_LVDS_2_P (U13) is PUDC_B on the MicroZed and is NOT used. The JX nets are used single-
# ended. Each line: port, JX net, ball. Bank I/O voltage comes from the carrier card (Vadj /
# VCCO of banks 34 and 35): LVCMOS33 below assumes a 3.3 V carrier and ADC DRVDD; change
# PSDRX_IOSTD to LVCMOS25 or LVCMOS18 to match yours.

# ------------------------------------------------------------------ forwarded ADC clocks
set_property PACKAGE_PIN N18  [get_ports adc_clk0_out]       ;# JX1_LVDS_12_P  ball N18  ADC0 CLK_A + CLK_B (MRCC pair, bank 34)
set_property PACKAGE_PIN K17  [get_ports adc_clk1_out]       ;# JX2_LVDS_11_P  ball K17  ADC1 CLK_A + CLK_B (MRCC pair, bank 35)

# ------------------------------------------------------------------ ADC0: ch0, ch1 on JX1 (bank 34)
set_property PACKAGE_PIN T11  [get_ports {adc_data[0]}]     ;# JX1_LVDS_0_P   ball T11  ADC0 D0_A (ch0)
set_property PACKAGE_PIN T10  [get_ports {adc_data[1]}]     ;# JX1_LVDS_0_N   ball T10  ADC0 D1_A (ch0)
set_property PACKAGE_PIN T12  [get_ports {adc_data[2]}]     ;# JX1_LVDS_1_P   ball T12  ADC0 D2_A (ch0)
set_property PACKAGE_PIN U12  [get_ports {adc_data[3]}]     ;# JX1_LVDS_1_N   ball U12  ADC0 D3_A (ch0)
set_property PACKAGE_PIN V12  [get_ports {adc_data[4]}]     ;# JX1_LVDS_3_P   ball V12  ADC0 D4_A (ch0)
set_property PACKAGE_PIN W13  [get_ports {adc_data[5]}]     ;# JX1_LVDS_3_N   ball W13  ADC0 D5_A (ch0)
set_property PACKAGE_PIN T14  [get_ports {adc_data[6]}]     ;# JX1_LVDS_4_P   ball T14  ADC0 D6_A (ch0)
set_property PACKAGE_PIN T15  [get_ports {adc_data[7]}]     ;# JX1_LVDS_4_N   ball T15  ADC0 D7_A (ch0)
set_property PACKAGE_PIN P14  [get_ports {adc_data[8]}]     ;# JX1_LVDS_5_P   ball P14  ADC0 D8_A (ch0)
set_property PACKAGE_PIN R14  [get_ports {adc_data[9]}]     ;# JX1_LVDS_5_N   ball R14  ADC0 D9_A (ch0)
set_property PACKAGE_PIN Y16  [get_ports {adc_data[10]}]    ;# JX1_LVDS_6_P   ball Y16  ADC0 D10_A (ch0)
set_property PACKAGE_PIN Y17  [get_ports {adc_data[11]}]    ;# JX1_LVDS_6_N   ball Y17  ADC0 D11_A (ch0)
set_property PACKAGE_PIN W14  [get_ports {adc_otr[0]}]      ;# JX1_LVDS_7_P   ball W14  ADC0 OTR_A (ch0)
set_property PACKAGE_PIN Y14  [get_ports {adc_data[12]}]    ;# JX1_LVDS_7_N   ball Y14  ADC0 D0_B (ch1)
set_property PACKAGE_PIN T16  [get_ports {adc_data[13]}]    ;# JX1_LVDS_8_P   ball T16  ADC0 D1_B (ch1)
set_property PACKAGE_PIN U17  [get_ports {adc_data[14]}]    ;# JX1_LVDS_8_N   ball U17  ADC0 D2_B (ch1)
set_property PACKAGE_PIN V15  [get_ports {adc_data[15]}]    ;# JX1_LVDS_9_P   ball V15  ADC0 D3_B (ch1)
set_property PACKAGE_PIN W15  [get_ports {adc_data[16]}]    ;# JX1_LVDS_9_N   ball W15  ADC0 D4_B (ch1)
set_property PACKAGE_PIN U14  [get_ports {adc_data[17]}]    ;# JX1_LVDS_10_P  ball U14  ADC0 D5_B (ch1)
set_property PACKAGE_PIN U15  [get_ports {adc_data[18]}]    ;# JX1_LVDS_10_N  ball U15  ADC0 D6_B (ch1)
set_property PACKAGE_PIN U18  [get_ports {adc_data[19]}]    ;# JX1_LVDS_11_P  ball U18  ADC0 D7_B (ch1)
set_property PACKAGE_PIN U19  [get_ports {adc_data[20]}]    ;# JX1_LVDS_11_N  ball U19  ADC0 D8_B (ch1)
set_property PACKAGE_PIN N20  [get_ports {adc_data[21]}]    ;# JX1_LVDS_13_P  ball N20  ADC0 D9_B (ch1)
set_property PACKAGE_PIN P20  [get_ports {adc_data[22]}]    ;# JX1_LVDS_13_N  ball P20  ADC0 D10_B (ch1)
set_property PACKAGE_PIN T20  [get_ports {adc_data[23]}]    ;# JX1_LVDS_14_P  ball T20  ADC0 D11_B (ch1)
set_property PACKAGE_PIN U20  [get_ports {adc_otr[1]}]      ;# JX1_LVDS_14_N  ball U20  ADC0 OTR_B (ch1)

# ------------------------------------------------------------------ ADC1: ch2, ch3 on JX2 (bank 35)
set_property PACKAGE_PIN C20  [get_ports {adc_data[24]}]    ;# JX2_LVDS_0_P   ball C20  ADC1 D0_A (ch2)
set_property PACKAGE_PIN B20  [get_ports {adc_data[25]}]    ;# JX2_LVDS_0_N   ball B20  ADC1 D1_A (ch2)
set_property PACKAGE_PIN B19  [get_ports {adc_data[26]}]    ;# JX2_LVDS_1_P   ball B19  ADC1 D2_A (ch2)
set_property PACKAGE_PIN A20  [get_ports {adc_data[27]}]    ;# JX2_LVDS_1_N   ball A20  ADC1 D3_A (ch2)
set_property PACKAGE_PIN E17  [get_ports {adc_data[28]}]    ;# JX2_LVDS_2_P   ball E17  ADC1 D4_A (ch2)
set_property PACKAGE_PIN D18  [get_ports {adc_data[29]}]    ;# JX2_LVDS_2_N   ball D18  ADC1 D5_A (ch2)
set_property PACKAGE_PIN D19  [get_ports {adc_data[30]}]    ;# JX2_LVDS_3_P   ball D19  ADC1 D6_A (ch2)
set_property PACKAGE_PIN D20  [get_ports {adc_data[31]}]    ;# JX2_LVDS_3_N   ball D20  ADC1 D7_A (ch2)
set_property PACKAGE_PIN E18  [get_ports {adc_data[32]}]    ;# JX2_LVDS_4_P   ball E18  ADC1 D8_A (ch2)
set_property PACKAGE_PIN E19  [get_ports {adc_data[33]}]    ;# JX2_LVDS_4_N   ball E19  ADC1 D9_A (ch2)
set_property PACKAGE_PIN F16  [get_ports {adc_data[34]}]    ;# JX2_LVDS_5_P   ball F16  ADC1 D10_A (ch2)
set_property PACKAGE_PIN F17  [get_ports {adc_data[35]}]    ;# JX2_LVDS_5_N   ball F17  ADC1 D11_A (ch2)
set_property PACKAGE_PIN L19  [get_ports {adc_otr[2]}]      ;# JX2_LVDS_6_P   ball L19  ADC1 OTR_A (ch2)
set_property PACKAGE_PIN L20  [get_ports {adc_data[36]}]    ;# JX2_LVDS_6_N   ball L20  ADC1 D0_B (ch3)
set_property PACKAGE_PIN M19  [get_ports {adc_data[37]}]    ;# JX2_LVDS_7_P   ball M19  ADC1 D1_B (ch3)
set_property PACKAGE_PIN M20  [get_ports {adc_data[38]}]    ;# JX2_LVDS_7_N   ball M20  ADC1 D2_B (ch3)
set_property PACKAGE_PIN M17  [get_ports {adc_data[39]}]    ;# JX2_LVDS_8_P   ball M17  ADC1 D3_B (ch3)
set_property PACKAGE_PIN M18  [get_ports {adc_data[40]}]    ;# JX2_LVDS_8_N   ball M18  ADC1 D4_B (ch3)
set_property PACKAGE_PIN K19  [get_ports {adc_data[41]}]    ;# JX2_LVDS_9_P   ball K19  ADC1 D5_B (ch3)
set_property PACKAGE_PIN J19  [get_ports {adc_data[42]}]    ;# JX2_LVDS_9_N   ball J19  ADC1 D6_B (ch3)
set_property PACKAGE_PIN H16  [get_ports {adc_data[43]}]    ;# JX2_LVDS_12_P  ball H16  ADC1 D7_B (ch3)
set_property PACKAGE_PIN H17  [get_ports {adc_data[44]}]    ;# JX2_LVDS_12_N  ball H17  ADC1 D8_B (ch3)
set_property PACKAGE_PIN J18  [get_ports {adc_data[45]}]    ;# JX2_LVDS_13_P  ball J18  ADC1 D9_B (ch3)
set_property PACKAGE_PIN H18  [get_ports {adc_data[46]}]    ;# JX2_LVDS_13_N  ball H18  ADC1 D10_B (ch3)
set_property PACKAGE_PIN G17  [get_ports {adc_data[47]}]    ;# JX2_LVDS_14_P  ball G17  ADC1 D11_B (ch3)
set_property PACKAGE_PIN G18  [get_ports {adc_otr[3]}]      ;# JX2_LVDS_14_N  ball G18  ADC1 OTR_B (ch3)

# ------------------------------------------------------------------ I/O standards
set PSDRX_IOSTD LVCMOS33
set_property IOSTANDARD $PSDRX_IOSTD [get_ports {adc_clk0_out adc_clk1_out adc_data[*] adc_otr[*]}]
set_property SLEW FAST [get_ports {adc_clk0_out adc_clk1_out}]

# ------------------------------------------------------------------ clocks
# FCLK_CLK0 (clk_fpga_0, 100 MHz) is created by the processing_system7 IP constraints;
# adc_clk is the divide-by-10 register of psdrx_adc_clkgen (10 MHz).
create_generated_clock -name adc_clk -source [get_pins -hierarchical -filter {NAME =~ *adc_clkgen_inst/div_reg_reg/C}] \
    -divide_by 10 [get_pins -hierarchical -filter {NAME =~ *adc_clkgen_inst/div_reg_reg/Q}]

# ------------------------------------------------------------------ input delays
# The ADC clock leaves through the ODDR (< 6 ns to the ADC pin including the trace); the ADC
# drives D/OTR t_PD = 2 .. 6 ns later (AD9238-class) plus < 1 ns of trace back. Captured on
# the next adc_clk edge 100 ns later: max 6 + 6 + 1 = 13 ns, min 2 ns.
set_input_delay -clock adc_clk -max 13.000 [get_ports {adc_data[*] adc_otr[*]}]
set_input_delay -clock adc_clk -min 2.000 [get_ports {adc_data[*] adc_otr[*]}]

# ------------------------------------------------------------------ clock-domain crossing
# adc_clk <-> clk_fpga_0 only through the Gray-pointer FIFO and 2-flop synchronisers
# (psdrx_async_fifo, psdrx_sync_bit, ASYNC_REG): the design treats them as unrelated, so
# bound the datapath delay to one fast period instead of timing them as synchronous.
set_max_delay -datapath_only -from [get_clocks adc_clk] -to [get_clocks clk_fpga_0] 10.000
set_max_delay -datapath_only -from [get_clocks clk_fpga_0] -to [get_clocks adc_clk] 10.000
