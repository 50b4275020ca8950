// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_isqrt: serial integer square root, root = floor(sqrt(x)).
 * Digit-by-digit (restoring) algorithm, no multiplier and one subtractor: one result bit
 * per cycle, done pulses W/2 + 1 cycles after start.  Model: math.isqrt.
 */
module psdrx_gold_isqrt #
(
    // input width (even)
    parameter W = 54
)
(
    input  wire             clk,
    input  wire             rst,
    input  wire             start,
    input  wire [W-1:0]     x,
    output wire             done,
    output wire [W/2-1:0]   root
);

initial begin
    if (W < 4 || (W % 2) != 0) begin
        $error("%m: W must be even and >= 4");
        $finish;
    end
end

reg [W-1:0] op_reg, res_reg, one_reg;
reg busy_reg, done_reg;

// res has no bit at or below the position of one (one = 4^j, res = root_so_far * 2^(j+1)),
// so res + one = res | one and (res >> 1) + one = (res >> 1) | one: no adders
wire [W-1:0] trial = res_reg | one_reg;
wire [W:0] diff = {1'b0, op_reg} - {1'b0, trial};     // diff[W]: op < trial

assign done = done_reg;
assign root = res_reg[W/2-1:0];

always @(posedge clk) begin
    done_reg <= 1'b0;
    if (start) begin
        op_reg <= x;
        res_reg <= 0;
        one_reg <= {2'b01, {(W-2){1'b0}}};
        busy_reg <= 1'b1;
    end else if (busy_reg) begin
        if (!diff[W]) begin
            op_reg <= diff[W-1:0];
            res_reg <= (res_reg >> 1) | one_reg;
        end else begin
            res_reg <= res_reg >> 1;
        end
        one_reg <= one_reg >> 2;
        if (one_reg[0] || one_reg[1]) begin
            busy_reg <= 1'b0;
            done_reg <= 1'b1;
        end
    end
    if (rst) begin
        busy_reg <= 1'b0;
        done_reg <= 1'b0;
    end
end

endmodule

`resetall
