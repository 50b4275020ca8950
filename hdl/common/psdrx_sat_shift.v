// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_sat_shift: arithmetic right shift with a chosen rounding mode and
 * saturation to a narrower signed width (combinational; the caller registers).
 *
 *   out = clamp(Q(in / 2**SHIFT), -2**(OUT_W-1), 2**(OUT_W-1)-1)
 *   ROUND = 0: floor (plain arithmetic shift)
 *   ROUND = 1: toward zero (magnitude truncation; used on IIR feedback so that
 *              zero input decays to exactly zero)
 *   ROUND = 2: round half up (floor(x + 2**(SHIFT-1)))
 * sat is 1 when the clamp was applied.
 */
module psdrx_sat_shift #
(
    // input width (signed two's complement)
    parameter IN_W = 48,
    // output width (signed two's complement)
    parameter OUT_W = 18,
    // right shift in bits (>= 0)
    parameter SHIFT = 22,
    // rounding mode: 0 floor, 1 toward zero, 2 half up
    parameter ROUND = 0
)
(
    input  wire [IN_W-1:0]  in,
    output wire [OUT_W-1:0] out,
    output wire             sat
);

// working width: the input plus one carry bit for the rounding bias, and at least
// OUT_W + SHIFT + 1 bits so that the result always has a sign bit above OUT_W
localparam EW = (IN_W + 1 > OUT_W + SHIFT + 1) ? IN_W + 1 : OUT_W + SHIFT + 1;
// bits above the output that must all equal its sign bit
localparam HW = EW - SHIFT - OUT_W;

initial begin
    if (IN_W < 2 || OUT_W < 2) begin
        $error("psdrx_sat_shift: IN_W and OUT_W must be >= 2");
        $finish;
    end
    if (SHIFT < 0 || SHIFT >= IN_W) begin
        $error("psdrx_sat_shift: SHIFT must be in [0, IN_W)");
        $finish;
    end
    if (ROUND < 0 || ROUND > 2) begin
        $error("psdrx_sat_shift: ROUND must be 0, 1 or 2");
        $finish;
    end
end

wire signed [EW-1:0] in_ext = {{(EW-IN_W){in[IN_W-1]}}, in};
/* verilator lint_off UNUSEDSIGNAL */
wire signed [EW-1:0] one = {{(EW-1){1'b0}}, 1'b1};
/* verilator lint_on UNUSEDSIGNAL */
wire signed [EW-1:0] bias;

generate
    if (SHIFT == 0 || ROUND == 0) begin : g_floor
        assign bias = {EW{1'b0}};
    end else if (ROUND == 1) begin : g_tz
        // add 2**SHIFT - 1 to negative values: floor becomes truncation toward zero
        assign bias = in[IN_W-1] ? ((one <<< SHIFT) - one) : {EW{1'b0}};
    end else begin : g_half
        assign bias = one <<< (SHIFT-1);
    end
endgenerate

wire signed [EW-1:0] sum = in_ext + bias;
/* verilator lint_off UNUSEDSIGNAL */
wire signed [EW-1:0] shifted = sum >>> SHIFT;
/* verilator lint_on UNUSEDSIGNAL */

// overflow: the bits above the output are not a sign extension of it
wire             sign = shifted[EW-SHIFT-1];
wire [HW:0]      upper = shifted[EW-SHIFT-1:OUT_W-1];
wire             over = !sign && (|upper);
wire             under = sign && !(&upper);
wire [OUT_W-1:0] max_v = {1'b0, {(OUT_W-1){1'b1}}};
wire [OUT_W-1:0] min_v = {1'b1, {(OUT_W-1){1'b0}}};

assign out = over ? max_v : (under ? min_v : shifted[OUT_W-1:0]);
assign sat = over | under;

endmodule

`resetall
