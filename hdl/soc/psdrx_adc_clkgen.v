// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_adc_clkgen: the ADC sample clock, generated from the fabric clock and forwarded to
 * the two ADCs (docs/adc.md "Clocking and capture").
 *
 * adc_clk = clk / DIV (50 % duty, free running, never reset so the ADC-domain reset can be
 * clocked through). With PSDRX_XILINX defined (the Vivado build, scripts/vivado/build.tcl)
 * the divided clock goes through a BUFG and leaves the chip through one ODDR per ADC
 * (clean forwarded clocks, IOB timing); without it (Icarus, Verilator, yosys) the same
 * signals are plain wires, so every simulator sees the identical clock.
 */
module psdrx_adc_clkgen #
(
    // fabric clock cycles per ADC clock cycle (even, >= 4): 10 gives 10 MHz from 100 MHz
    parameter DIV = 10
)
(
    input  wire  clk,

    /*
     * ADC clock: capture domain and the two forwarded pins
     */
    output wire  adc_clk,
    output wire  adc_clk0_out,
    output wire  adc_clk1_out
);

localparam CW = $clog2(DIV);

initial begin
    if (DIV < 4 || DIV % 2 != 0 || DIV > 1024) begin
        $error("%m: DIV must be even and 4 .. 1024");
        $finish;
    end
end

reg [CW-1:0] cnt_reg;
reg          div_reg;

// power-up state (FPGA configuration and simulation); the divider is never reset
initial begin
    cnt_reg = {CW{1'b0}};
    div_reg = 1'b0;
end

always @(posedge clk) begin
    if ({{(32-CW){1'b0}}, cnt_reg} == DIV / 2 - 1) begin
        cnt_reg <= {CW{1'b0}};
        div_reg <= !div_reg;
    end else begin
        cnt_reg <= cnt_reg + 1'b1;
    end
end

`ifdef PSDRX_XILINX
BUFG adc_bufg_inst (.I(div_reg), .O(adc_clk));
ODDR #(.DDR_CLK_EDGE("SAME_EDGE"), .INIT(1'b0), .SRTYPE("SYNC"))
adc_oddr0_inst (.Q(adc_clk0_out), .C(adc_clk), .CE(1'b1), .D1(1'b1), .D2(1'b0), .R(1'b0), .S(1'b0));
ODDR #(.DDR_CLK_EDGE("SAME_EDGE"), .INIT(1'b0), .SRTYPE("SYNC"))
adc_oddr1_inst (.Q(adc_clk1_out), .C(adc_clk), .CE(1'b1), .D1(1'b1), .D2(1'b0), .R(1'b0), .S(1'b0));
`else
assign adc_clk = div_reg;
assign adc_clk0_out = div_reg;
assign adc_clk1_out = div_reg;
`endif

endmodule

`resetall
