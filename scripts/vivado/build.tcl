# psdrx: non-project Vivado build for the Avnet MicroZed 7010 / 7020.
#
#   vivado -mode batch -source scripts/vivado/build.tcl -tclargs <repo> <7010|7020> <outdir>
#   (make bitstream [MICROZED=7020] runs exactly this)
#
# Block design: processing_system7 configured explicitly for the MicroZed (no board files:
# the board preset disables M_AXI_GP0), FCLK_CLK0 = 100 MHz, M_AXI_GP0 -> AXI interconnect ->
# psdrx_top (RTL module reference) at 0x43C0_0000 / 64 KiB, psdrx_top irq -> IRQ_F2P[0].
# Then synth_design, opt/place/phys_opt/route, a timing check that fails the build on any
# setup or hold violation, write_bitstream, write_hw_platform (XSA) and bootgen ->
# <outdir>/psdrx.bit.bin for the Linux FPGA manager. IP names carry no version.

proc psdrx_usage {} {
    puts stderr "usage: vivado -mode batch -source build.tcl -tclargs <repo> <7010|7020> <outdir>"
    exit 2
}

# ---------------------------------------------------------------------- arguments
if {[llength $argv] != 3} { psdrx_usage }
set repo    [file normalize [lindex $argv 0]]
set variant [lindex $argv 1]
set out     [file normalize [lindex $argv 2]]

switch -- $variant {
    7010    { set part xc7z010clg400-1 }
    7020    { set part xc7z020clg400-1 }
    default { puts stderr "build.tcl: MICROZED must be 7010 or 7020, got '$variant'"; exit 2 }
}
file mkdir $out
puts "psdrx: MicroZed $variant, part $part, output $out"

# ---------------------------------------------------------------------- sources
# Every RTL file of the PL (one module per file); psdrx_top is the module reference.
proc psdrx_rtl_sources {repo} {
    set files {}
    foreach dir {hdl/common hdl/adc hdl/tone hdl/gold hdl/soc hdl/soc/gen} {
        foreach f [lsort [glob -nocomplain -directory [file join $repo $dir] *.v]] {
            lappend files $f
        }
    }
    return $files
}

# ---------------------------------------------------------------------- PS7 configuration
# MicroZed 7010/7020 (both): 33.333 MHz PS_CLK, 1 GB DDR3 (2 x MT41K256M16RE-125, 32 bit),
# QSPI, ENET0 RGMII on MIO 16..27 + MDIO 52/53, USB0 on MIO 28..39 (reset MIO 7), SD0 on
# MIO 40..45 (CD 46, WP 50), UART1 on MIO 48/49, MIO bank 0 at 3.3 V, bank 1 at 1.8 V.
# DDR trace delays are the MicroZed board values.
proc psdrx_ps7_config {} {
    return [dict create \
        CONFIG.PCW_PRESET_BANK0_VOLTAGE            {LVCMOS 3.3V} \
        CONFIG.PCW_PRESET_BANK1_VOLTAGE            {LVCMOS 1.8V} \
        CONFIG.PCW_CRYSTAL_PERIPHERAL_FREQMHZ      {33.333333} \
        CONFIG.PCW_APU_PERIPHERAL_FREQMHZ          {666.666666} \
        CONFIG.PCW_UIPARAM_DDR_PARTNO              {MT41K256M16 RE-125} \
        CONFIG.PCW_UIPARAM_DDR_BUS_WIDTH           {32 Bit} \
        CONFIG.PCW_UIPARAM_DDR_FREQ_MHZ            {533.333313} \
        CONFIG.PCW_UIPARAM_DDR_USE_INTERNAL_VREF   {1} \
        CONFIG.PCW_UIPARAM_DDR_TRAIN_WRITE_LEVEL   {1} \
        CONFIG.PCW_UIPARAM_DDR_TRAIN_READ_GATE     {1} \
        CONFIG.PCW_UIPARAM_DDR_TRAIN_DATA_EYE      {1} \
        CONFIG.PCW_UIPARAM_DDR_DQS_TO_CLK_DELAY_0  {-0.073} \
        CONFIG.PCW_UIPARAM_DDR_DQS_TO_CLK_DELAY_1  {-0.072} \
        CONFIG.PCW_UIPARAM_DDR_DQS_TO_CLK_DELAY_2  {0.024} \
        CONFIG.PCW_UIPARAM_DDR_DQS_TO_CLK_DELAY_3  {0.023} \
        CONFIG.PCW_UIPARAM_DDR_BOARD_DELAY0        {0.294} \
        CONFIG.PCW_UIPARAM_DDR_BOARD_DELAY1        {0.298} \
        CONFIG.PCW_UIPARAM_DDR_BOARD_DELAY2        {0.338} \
        CONFIG.PCW_UIPARAM_DDR_BOARD_DELAY3        {0.334} \
        CONFIG.PCW_QSPI_PERIPHERAL_ENABLE          {1} \
        CONFIG.PCW_QSPI_GRP_SINGLE_SS_ENABLE       {1} \
        CONFIG.PCW_QSPI_GRP_FBCLK_ENABLE           {1} \
        CONFIG.PCW_ENET0_PERIPHERAL_ENABLE         {1} \
        CONFIG.PCW_ENET0_ENET0_IO                  {MIO 16 .. 27} \
        CONFIG.PCW_ENET0_GRP_MDIO_ENABLE           {1} \
        CONFIG.PCW_ENET0_GRP_MDIO_IO               {MIO 52 .. 53} \
        CONFIG.PCW_ENET0_PERIPHERAL_FREQMHZ        {1000 Mbps} \
        CONFIG.PCW_USB0_PERIPHERAL_ENABLE          {1} \
        CONFIG.PCW_USB0_USB0_IO                    {MIO 28 .. 39} \
        CONFIG.PCW_USB0_RESET_ENABLE               {1} \
        CONFIG.PCW_USB0_RESET_IO                   {MIO 7} \
        CONFIG.PCW_SD0_PERIPHERAL_ENABLE           {1} \
        CONFIG.PCW_SD0_SD0_IO                      {MIO 40 .. 45} \
        CONFIG.PCW_SD0_GRP_CD_ENABLE               {1} \
        CONFIG.PCW_SD0_GRP_CD_IO                   {MIO 46} \
        CONFIG.PCW_SD0_GRP_WP_ENABLE               {1} \
        CONFIG.PCW_SD0_GRP_WP_IO                   {MIO 50} \
        CONFIG.PCW_SDIO_PERIPHERAL_FREQMHZ         {50} \
        CONFIG.PCW_UART1_PERIPHERAL_ENABLE         {1} \
        CONFIG.PCW_UART1_UART1_IO                  {MIO 48 .. 49} \
        CONFIG.PCW_UART_PERIPHERAL_FREQMHZ         {50} \
        CONFIG.PCW_GPIO_MIO_GPIO_ENABLE            {1} \
        CONFIG.PCW_TTC0_PERIPHERAL_ENABLE          {1} \
        CONFIG.PCW_FPGA0_PERIPHERAL_FREQMHZ        {100} \
        CONFIG.PCW_EN_CLK0_PORT                    {1} \
        CONFIG.PCW_EN_RST0_PORT                    {1} \
        CONFIG.PCW_USE_M_AXI_GP0                   {1} \
        CONFIG.PCW_USE_S_AXI_HP0                   {0} \
        CONFIG.PCW_USE_FABRIC_INTERRUPT            {1} \
        CONFIG.PCW_IRQ_F2P_INTR                    {1} \
        CONFIG.PCW_NUM_F2P_INTR_INPUTS             {1} \
    ]
}

# ---------------------------------------------------------------------- block design
proc psdrx_block_design {} {
    create_bd_design system

    set ps7 [create_bd_cell -type ip -vlnv xilinx.com:ip:processing_system7 ps7]
    set_property -dict [psdrx_ps7_config] $ps7
    apply_bd_automation -rule xilinx.com:bd_rule:processing_system7 \
        -config {make_external "FIXED_IO, DDR" apply_board_preset "0" Master "Disable" Slave "Disable"} $ps7

    set rst [create_bd_cell -type ip -vlnv xilinx.com:ip:proc_sys_reset rst_fclk0]
    set ic  [create_bd_cell -type ip -vlnv xilinx.com:ip:axi_interconnect axi_ic]
    set_property -dict [list CONFIG.NUM_SI {1} CONFIG.NUM_MI {1}] $ic
    set top [create_bd_cell -type module -reference psdrx_top psdrx]

    # clock and reset: FCLK_CLK0 (100 MHz) everywhere, synchronous active-high rst for psdrx
    set fclk [get_bd_pins ps7/FCLK_CLK0]
    connect_bd_net $fclk [get_bd_pins ps7/M_AXI_GP0_ACLK] [get_bd_pins rst_fclk0/slowest_sync_clk] \
        [get_bd_pins axi_ic/ACLK] [get_bd_pins axi_ic/S00_ACLK] [get_bd_pins axi_ic/M00_ACLK] \
        [get_bd_pins psdrx/clk]
    connect_bd_net [get_bd_pins ps7/FCLK_RESET0_N] [get_bd_pins rst_fclk0/ext_reset_in]
    connect_bd_net [get_bd_pins rst_fclk0/interconnect_aresetn] [get_bd_pins axi_ic/ARESETN]
    connect_bd_net [get_bd_pins rst_fclk0/peripheral_aresetn] [get_bd_pins axi_ic/S00_ARESETN] \
        [get_bd_pins axi_ic/M00_ARESETN]
    connect_bd_net [get_bd_pins rst_fclk0/peripheral_reset] [get_bd_pins psdrx/rst]

    # register bus and interrupt
    connect_bd_intf_net [get_bd_intf_pins ps7/M_AXI_GP0] [get_bd_intf_pins axi_ic/S00_AXI]
    connect_bd_intf_net [get_bd_intf_pins axi_ic/M00_AXI] [get_bd_intf_pins psdrx/s_axil]
    connect_bd_net [get_bd_pins psdrx/irq] [get_bd_pins ps7/IRQ_F2P]

    # every other psdrx_top pin (the ADC interface) becomes a top-level port of the same name
    foreach pin [get_bd_pins -of_objects $top] {
        set name [get_property NAME $pin]
        if {[regexp {^(clk|rst|irq|s_axil_.*)$} $name]} { continue }
        set dir  [get_property DIR $pin]
        set left [get_property LEFT $pin]
        if {$left ne ""} {
            set port [create_bd_port -dir $dir -from $left -to [get_property RIGHT $pin] $name]
        } else {
            set port [create_bd_port -dir $dir $name]
        }
        connect_bd_net $port $pin
    }

    assign_bd_address -target_address_space [get_bd_addr_spaces ps7/Data] \
        -offset 0x43C00000 -range 64K [get_bd_addr_segs psdrx/s_axil/reg0]
    validate_bd_design
    save_bd_design
}

# ---------------------------------------------------------------------- timing gate
# Fails the build on any setup (WNS) or hold (WHS) violation.
proc psdrx_check_timing {rpt_dir} {
    report_timing_summary -max_paths 20 -file [file join $rpt_dir timing_summary.rpt]
    set wns [get_property SLACK [get_timing_paths -max_paths 1 -nworst 1 -setup]]
    set whs [get_property SLACK [get_timing_paths -max_paths 1 -nworst 1 -hold]]
    puts "psdrx: WNS = $wns ns, WHS = $whs ns"
    if {$wns eq "" || $whs eq ""} {
        error "psdrx: timing check found no constrained paths"
    }
    if {$wns < 0 || $whs < 0} {
        error "psdrx: timing violated (WNS $wns ns, WHS $whs ns), see $rpt_dir/timing_summary.rpt"
    }
}

# ---------------------------------------------------------------------- flow
set prj [file join $out prj]
create_project -force psdrx_bd $prj -part $part
set_property target_language Verilog [current_project]
add_files -norecurse [psdrx_rtl_sources $repo]
# PSDRX_XILINX selects the BUFG/ODDR clock forwarding of psdrx_adc_clkgen (simulators use wires)
set_property verilog_define {PSDRX_XILINX} [current_fileset]
update_compile_order -fileset sources_1

psdrx_block_design
set bd [get_files system.bd]
set_property synth_checkpoint_mode None $bd
generate_target all $bd
set wrapper [make_wrapper -files $bd -top]
add_files -norecurse $wrapper
set_property top system_wrapper [current_fileset]
read_xdc [file join $repo constraints psdrx_microzed.xdc]

synth_design -top system_wrapper -part $part -verilog_define PSDRX_XILINX
write_checkpoint -force [file join $out post_synth.dcp]
report_utilization -file [file join $out utilization_synth.rpt]
opt_design
place_design
phys_opt_design
route_design
write_checkpoint -force [file join $out post_route.dcp]
report_utilization -file [file join $out utilization.rpt]
psdrx_check_timing $out

set bit [file join $out psdrx.bit]
write_bitstream -force $bit
write_hw_platform -fixed -include_bit -force -file [file join $out psdrx.xsa]

# .bit.bin for the Linux FPGA manager (fpgautil / firmware-name in the overlay)
set bif [file join $out psdrx.bif]
set fh [open $bif w]
puts $fh "all:\n{\n    $bit\n}"
close $fh
exec bootgen -image $bif -arch zynq -process_bitstream bin -w on
puts "psdrx: done: $bit.bin, [file join $out psdrx.xsa]"
