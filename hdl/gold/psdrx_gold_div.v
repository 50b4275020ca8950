// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_div: serial unsigned division with a saturated QW-bit quotient,
 *   q = min(floor(num / den), 2^QW - 1)   (den = 0 gives 2^QW - 1).
 * The quotient saturates iff den = 0 or num >= den * 2^QW, i.e. (num >> QW) >= den;
 * otherwise the remainder starts at num >> QW (< den) and the QW low bits of num are
 * shifted in one per cycle (restoring long division, one (DW+1)-bit subtractor).
 * done pulses QW + 1 cycles after start.
 */
module psdrx_gold_div #
(
    // dividend width
    parameter NW = 52,
    // divisor width
    parameter DW = 47,
    // quotient width
    parameter QW = 16
)
(
    input  wire             clk,
    input  wire             rst,
    input  wire             start,
    input  wire [NW-1:0]    num,
    input  wire [DW-1:0]    den,
    output wire             done,
    output wire [QW-1:0]    quot
);

localparam HW = (NW - QW > DW) ? NW - QW : DW;     // compare width of num >> QW and den

initial begin
    if (DW < 1 || QW < 2 || NW <= QW) begin
        $error("%m: need DW >= 1, QW >= 2, NW > QW");
        $finish;
    end
end

reg [DW-1:0] rem_reg, den_reg;
reg [QW-1:0] lo_reg, q_reg;
reg [$clog2(QW+1)-1:0] cnt_reg;
reg busy_reg, done_reg;

wire [HW-1:0] num_hi = {{(HW-(NW-QW)){1'b0}}, num[NW-1:QW]};
wire [HW-1:0] den_x = {{(HW-DW){1'b0}}, den};
wire sat = (den == 0) || (num_hi >= den_x);

// rem < den: 2 rem + bit < 2^(DW+1)
wire [DW:0] r2 = {rem_reg, lo_reg[QW-1]};
wire [DW+1:0] diff = {1'b0, r2} - {2'b00, den_reg};     // diff[DW+1]: r2 < den

assign done = done_reg;
assign quot = q_reg;

always @(posedge clk) begin
    done_reg <= 1'b0;
    if (start) begin
        // without saturation num >> QW < den < 2^DW
        rem_reg <= num_hi[DW-1:0];
        lo_reg <= num[QW-1:0];
        den_reg <= den;
        q_reg <= sat ? {QW{1'b1}} : {QW{1'b0}};
        cnt_reg <= QW[$clog2(QW+1)-1:0];
        busy_reg <= !sat;
        done_reg <= sat;
    end else if (busy_reg) begin
        if (!diff[DW+1]) begin
            rem_reg <= diff[DW-1:0];
            q_reg <= {q_reg[QW-2:0], 1'b1};
        end else begin
            rem_reg <= r2[DW-1:0];
            q_reg <= {q_reg[QW-2:0], 1'b0};
        end
        lo_reg <= {lo_reg[QW-2:0], 1'b0};
        cnt_reg <= cnt_reg - 1'b1;
        if (cnt_reg == 1) begin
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
