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
 *   ROUND = 3: round half away from zero (symmetric rounding)
 * TZ_BELOW > 0: inputs with -2**(SHIFT+TZ_BELOW) <= in < 2**(SHIFT+TZ_BELOW) are
 *   truncated toward zero whatever ROUND says (the limit-cycle-free quantiser of
 *   psdrx_iir_bank: unbiased rounding for large values, magnitude truncation near 0).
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
    // rounding mode: 0 floor, 1 toward zero, 2 half up, 3 half away from zero
    parameter ROUND = 0,
    // truncate toward zero below 2**(SHIFT+TZ_BELOW) in magnitude (0: off)
    parameter TZ_BELOW = 0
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
        $error("%m: IN_W and OUT_W must be >= 2");
        $finish;
    end
    if (SHIFT < 0 || SHIFT >= IN_W) begin
        $error("%m: SHIFT must be in [0, IN_W)");
        $finish;
    end
    if (ROUND < 0 || ROUND > 3) begin
        $error("%m: ROUND must be 0, 1, 2 or 3");
        $finish;
    end
    if (TZ_BELOW < 0 || SHIFT + TZ_BELOW >= IN_W) begin
        $error("%m: TZ_BELOW must be >= 0 and SHIFT+TZ_BELOW < IN_W");
        $finish;
    end
end

wire signed [EW-1:0] in_ext = {{(EW-IN_W){in[IN_W-1]}}, in};
/* verilator lint_off UNUSEDSIGNAL */
wire signed [EW-1:0] one = {{(EW-1){1'b0}}, 1'b1};
/* verilator lint_on UNUSEDSIGNAL */
wire signed [EW-1:0] bias;

// magnitude below the toward-zero threshold: bits from SHIFT+TZ_BELOW up are a sign extension
wire neg = in[IN_W-1];
wire in_small;
generate
    if (TZ_BELOW > 0) begin : g_small
        wire [IN_W-SHIFT-TZ_BELOW-1:0] top = in[IN_W-1:SHIFT+TZ_BELOW];
        assign in_small = neg ? (&top) : !(|top);
    end else begin : g_nosmall
        assign in_small = 1'b0;
    end
endgenerate

wire signed [EW-1:0] bias_tz = neg ? ((one <<< SHIFT) - one) : {EW{1'b0}};
wire signed [EW-1:0] bias_mode;

generate
    if (SHIFT == 0 || ROUND == 0) begin : g_floor
        assign bias_mode = {EW{1'b0}};
    end else if (ROUND == 1) begin : g_tz
        // add 2**SHIFT - 1 to negative values: floor becomes truncation toward zero
        assign bias_mode = bias_tz;
    end else if (ROUND == 2) begin : g_half
        assign bias_mode = one <<< (SHIFT-1);
    end else begin : g_away
        // half away from zero: + 2**(SHIFT-1) for positive, + 2**(SHIFT-1) - 1 for negative
        assign bias_mode = neg ? ((one <<< (SHIFT-1)) - one) : (one <<< (SHIFT-1));
    end
endgenerate

assign bias = (in_small && SHIFT > 0) ? bias_tz : bias_mode;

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
