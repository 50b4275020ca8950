// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * Test wrapper: six psdrx_sat_shift configurations side by side (the ones the
 * tone, Gold and ADC paths use plus corner cases), each with its own input.
 */
module sat_shift_tb (
    input  wire [44:0] in0,  output wire [24:0] out0, output wire sat0,
    input  wire [24:0] in1,  output wire [17:0] out1, output wire sat1,
    input  wire [27:0] in2,  output wire [24:0] out2, output wire sat2,
    input  wire [15:0] in3,  output wire [11:0] out3, output wire sat3,
    input  wire [11:0] in4,  output wire [15:0] out4, output wire sat4,
    input  wire [19:0] in5,  output wire [7:0]  out5, output wire sat5
);

psdrx_sat_shift #(.IN_W(45), .OUT_W(25), .SHIFT(16), .ROUND(3), .TZ_BELOW(12)) u0 (.in(in0), .out(out0), .sat(sat0));
psdrx_sat_shift #(.IN_W(25), .OUT_W(18), .SHIFT(7),  .ROUND(3)) u1 (.in(in1), .out(out1), .sat(sat1));
psdrx_sat_shift #(.IN_W(28), .OUT_W(25), .SHIFT(2),  .ROUND(0)) u2 (.in(in2), .out(out2), .sat(sat2));
psdrx_sat_shift #(.IN_W(16), .OUT_W(12), .SHIFT(0),  .ROUND(0)) u3 (.in(in3), .out(out3), .sat(sat3));
psdrx_sat_shift #(.IN_W(12), .OUT_W(16), .SHIFT(3),  .ROUND(2)) u4 (.in(in4), .out(out4), .sat(sat4));
psdrx_sat_shift #(.IN_W(20), .OUT_W(8),  .SHIFT(5),  .ROUND(1)) u5 (.in(in5), .out(out5), .sat(sat5));

endmodule

`resetall
