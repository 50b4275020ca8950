// SPDX-License-Identifier: MIT
/*
 * open_blink: the smallest design of the open flow's self-test (make test-open-blink):
 * the PS7's FCLK_CLK0 through a BUFG clocks a 26-bit counter whose top bit drives
 * adc_clk0_out's pin (N18). It checks the toolchain and the FASM -> frames -> .bit path in
 * about a minute; the design itself is never loaded on a board.
 */
`resetall
`timescale 1ns / 1ps
`default_nettype none

module open_blink (
    output wire led
);

wire [3:0] fclk;
wire       clk;

PS7 ps7_inst (.FCLKCLK(fclk));
BUFG clk_bufg_inst (.I(fclk[0]), .O(clk));

reg [25:0] cnt_reg = 26'd0;
always @(posedge clk) begin
    cnt_reg <= cnt_reg + 26'd1;
end

assign led = cnt_reg[25];

endmodule

`resetall
