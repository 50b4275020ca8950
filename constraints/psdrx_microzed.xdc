# psdrx pin and timing constraints for the Avnet MicroZed 7010 / 7020 (CLG400), used by
# scripts/vivado/build.tcl. Every psdrx_top board port is constrained here and every port
# named here exists on psdrx_top (checked by sim/tb/soc_build/test_soc_build.py).
#
# ADC: two AD9238-class dual 12-bit parallel-CMOS ADCs (docs/adc.md), 10 MS/s, sampled on
# the rising edge of adc_clk (the ADCs' common sample clock, 10 MHz, from the carrier card).
#   ADC A (channel order [X1,X2,Y1,Y2]: ch0 = X1, ch1 = X2) on JX1 = bank 34
#   ADC B (ch2 = Y1, ch3 = Y2) on JX2 = bank 35, adc_clk on JX2_LVDS_11_P (K17, IO_L12P_T1_MRCC_35)
# JX1_LVDS_2_P (U13) is PUDC_B on the MicroZed and is NOT used. The JX nets are used single-ended.
# Each line: port, JX net, ball. Bank I/O voltage comes from the carrier card (Vadj / VCCO of
# banks 34 and 35): LVCMOS33 below assumes a 3.3 V carrier; change PSDRX_IOSTD to LVCMOS25 or
# LVCMOS18 to match yours (the ADC's DRVDD must match too).

# ------------------------------------------------------------------ ADC sample clock
set_property PACKAGE_PIN K17 [get_ports adc_clk]            ;# JX2_LVDS_11_P  ball K17 (MRCC, bank 35)

# ------------------------------------------------------------------ ADC A: ch0, ch1 on JX1 (bank 34)
set_property PACKAGE_PIN T11  [get_ports {adc_data[0]}]     ;# JX1_LVDS_0_P   ball T11  ch0 D0
set_property PACKAGE_PIN T10  [get_ports {adc_data[1]}]     ;# JX1_LVDS_0_N   ball T10  ch0 D1
set_property PACKAGE_PIN T12  [get_ports {adc_data[2]}]     ;# JX1_LVDS_1_P   ball T12  ch0 D2
set_property PACKAGE_PIN U12  [get_ports {adc_data[3]}]     ;# JX1_LVDS_1_N   ball U12  ch0 D3
set_property PACKAGE_PIN V12  [get_ports {adc_data[4]}]     ;# JX1_LVDS_3_P   ball V12  ch0 D4
set_property PACKAGE_PIN W13  [get_ports {adc_data[5]}]     ;# JX1_LVDS_3_N   ball W13  ch0 D5
set_property PACKAGE_PIN T14  [get_ports {adc_data[6]}]     ;# JX1_LVDS_4_P   ball T14  ch0 D6
set_property PACKAGE_PIN T15  [get_ports {adc_data[7]}]     ;# JX1_LVDS_4_N   ball T15  ch0 D7
set_property PACKAGE_PIN P14  [get_ports {adc_data[8]}]     ;# JX1_LVDS_5_P   ball P14  ch0 D8
set_property PACKAGE_PIN R14  [get_ports {adc_data[9]}]     ;# JX1_LVDS_5_N   ball R14  ch0 D9
set_property PACKAGE_PIN Y16  [get_ports {adc_data[10]}]    ;# JX1_LVDS_6_P   ball Y16  ch0 D10
set_property PACKAGE_PIN Y17  [get_ports {adc_data[11]}]    ;# JX1_LVDS_6_N   ball Y17  ch0 D11
set_property PACKAGE_PIN W14  [get_ports {adc_otr[0]}]      ;# JX1_LVDS_7_P   ball W14  ch0 OTR
set_property PACKAGE_PIN Y14  [get_ports {adc_data[12]}]    ;# JX1_LVDS_7_N   ball Y14  ch1 D0
set_property PACKAGE_PIN T16  [get_ports {adc_data[13]}]    ;# JX1_LVDS_8_P   ball T16  ch1 D1
set_property PACKAGE_PIN U17  [get_ports {adc_data[14]}]    ;# JX1_LVDS_8_N   ball U17  ch1 D2
set_property PACKAGE_PIN V15  [get_ports {adc_data[15]}]    ;# JX1_LVDS_9_P   ball V15  ch1 D3
set_property PACKAGE_PIN W15  [get_ports {adc_data[16]}]    ;# JX1_LVDS_9_N   ball W15  ch1 D4
set_property PACKAGE_PIN U14  [get_ports {adc_data[17]}]    ;# JX1_LVDS_10_P  ball U14  ch1 D5
set_property PACKAGE_PIN U15  [get_ports {adc_data[18]}]    ;# JX1_LVDS_10_N  ball U15  ch1 D6
set_property PACKAGE_PIN U18  [get_ports {adc_data[19]}]    ;# JX1_LVDS_11_P  ball U18  ch1 D7
set_property PACKAGE_PIN U19  [get_ports {adc_data[20]}]    ;# JX1_LVDS_11_N  ball U19  ch1 D8
set_property PACKAGE_PIN N18  [get_ports {adc_data[21]}]    ;# JX1_LVDS_12_P  ball N18  ch1 D9
set_property PACKAGE_PIN P19  [get_ports {adc_data[22]}]    ;# JX1_LVDS_12_N  ball P19  ch1 D10
set_property PACKAGE_PIN N20  [get_ports {adc_data[23]}]    ;# JX1_LVDS_13_P  ball N20  ch1 D11
set_property PACKAGE_PIN P20  [get_ports {adc_otr[1]}]      ;# JX1_LVDS_13_N  ball P20  ch1 OTR

# ------------------------------------------------------------------ ADC B: ch2, ch3 on JX2 (bank 35)
set_property PACKAGE_PIN C20  [get_ports {adc_data[24]}]    ;# JX2_LVDS_0_P   ball C20  ch2 D0
set_property PACKAGE_PIN B20  [get_ports {adc_data[25]}]    ;# JX2_LVDS_0_N   ball B20  ch2 D1
set_property PACKAGE_PIN B19  [get_ports {adc_data[26]}]    ;# JX2_LVDS_1_P   ball B19  ch2 D2
set_property PACKAGE_PIN A20  [get_ports {adc_data[27]}]    ;# JX2_LVDS_1_N   ball A20  ch2 D3
set_property PACKAGE_PIN E17  [get_ports {adc_data[28]}]    ;# JX2_LVDS_2_P   ball E17  ch2 D4
set_property PACKAGE_PIN D18  [get_ports {adc_data[29]}]    ;# JX2_LVDS_2_N   ball D18  ch2 D5
set_property PACKAGE_PIN D19  [get_ports {adc_data[30]}]    ;# JX2_LVDS_3_P   ball D19  ch2 D6
set_property PACKAGE_PIN D20  [get_ports {adc_data[31]}]    ;# JX2_LVDS_3_N   ball D20  ch2 D7
set_property PACKAGE_PIN E18  [get_ports {adc_data[32]}]    ;# JX2_LVDS_4_P   ball E18  ch2 D8
set_property PACKAGE_PIN E19  [get_ports {adc_data[33]}]    ;# JX2_LVDS_4_N   ball E19  ch2 D9
set_property PACKAGE_PIN F16  [get_ports {adc_data[34]}]    ;# JX2_LVDS_5_P   ball F16  ch2 D10
set_property PACKAGE_PIN F17  [get_ports {adc_data[35]}]    ;# JX2_LVDS_5_N   ball F17  ch2 D11
set_property PACKAGE_PIN L19  [get_ports {adc_otr[2]}]      ;# JX2_LVDS_6_P   ball L19  ch2 OTR
set_property PACKAGE_PIN L20  [get_ports {adc_data[36]}]    ;# JX2_LVDS_6_N   ball L20  ch3 D0
set_property PACKAGE_PIN M19  [get_ports {adc_data[37]}]    ;# JX2_LVDS_7_P   ball M19  ch3 D1
set_property PACKAGE_PIN M20  [get_ports {adc_data[38]}]    ;# JX2_LVDS_7_N   ball M20  ch3 D2
set_property PACKAGE_PIN M17  [get_ports {adc_data[39]}]    ;# JX2_LVDS_8_P   ball M17  ch3 D3
set_property PACKAGE_PIN M18  [get_ports {adc_data[40]}]    ;# JX2_LVDS_8_N   ball M18  ch3 D4
set_property PACKAGE_PIN K19  [get_ports {adc_data[41]}]    ;# JX2_LVDS_9_P   ball K19  ch3 D5
set_property PACKAGE_PIN J19  [get_ports {adc_data[42]}]    ;# JX2_LVDS_9_N   ball J19  ch3 D6
set_property PACKAGE_PIN H16  [get_ports {adc_data[43]}]    ;# JX2_LVDS_12_P  ball H16  ch3 D7
set_property PACKAGE_PIN H17  [get_ports {adc_data[44]}]    ;# JX2_LVDS_12_N  ball H17  ch3 D8
set_property PACKAGE_PIN J18  [get_ports {adc_data[45]}]    ;# JX2_LVDS_13_P  ball J18  ch3 D9
set_property PACKAGE_PIN H18  [get_ports {adc_data[46]}]    ;# JX2_LVDS_13_N  ball H18  ch3 D10
set_property PACKAGE_PIN G17  [get_ports {adc_data[47]}]    ;# JX2_LVDS_14_P  ball G17  ch3 D11
set_property PACKAGE_PIN G18  [get_ports {adc_otr[3]}]      ;# JX2_LVDS_14_N  ball G18  ch3 OTR

# ------------------------------------------------------------------ I/O standards
set PSDRX_IOSTD LVCMOS33
set_property IOSTANDARD $PSDRX_IOSTD [get_ports {adc_clk adc_data[*] adc_otr[*]}]

# ------------------------------------------------------------------ clocks
# FCLK_CLK0 (clk_fpga_0, 100 MHz) is created by the processing_system7 IP constraints.
create_clock -name adc_clk -period 100.000 [get_ports adc_clk]

# ------------------------------------------------------------------ input delays
# AD9238-class output delay after the sampling edge: 2.0 .. 6.0 ns (data sheet t_PD plus
# board skew), relative to adc_clk at the FPGA pin; 100 ns period leaves ample margin.
set_input_delay -clock adc_clk -max 6.000 [get_ports {adc_data[*] adc_otr[*]}]
set_input_delay -clock adc_clk -min 2.000 [get_ports {adc_data[*] adc_otr[*]}]

# ------------------------------------------------------------------ clock-domain crossing
# adc_clk <-> clk_fpga_0 only through the Gray-pointer FIFO and 2-flop synchronisers
# (psdrx_async_fifo, psdrx_sync_bit, ASYNC_REG): bound the datapath delay to one fast period.
set_max_delay -datapath_only -from [get_clocks adc_clk] -to [get_clocks clk_fpga_0] 10.000
set_max_delay -datapath_only -from [get_clocks clk_fpga_0] -to [get_clocks adc_clk] 10.000
