// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_div: serial unsigned division with a saturated QW-bit quotient,
 *   q = min(floor(num / den), 2^QW - 1)   (den = 0 gives 2^QW - 1).
 * Restoring division, one quotient bit per cycle; done pulses QW + 1 cycles after start.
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

localparam XW = (NW > DW + QW ? NW : DW + QW) + 1;

initial begin
    if (NW < 1 || DW < 1 || QW < 1) begin
        $error("psdrx_gold_div: widths must be >= 1");
        $finish;
    end
end

reg [XW-1:0] rem_reg, dsh_reg;
reg [QW-1:0] q_reg;
reg [$clog2(QW+1)-1:0] cnt_reg;
reg busy_reg, done_reg;

wire [XW-1:0] num_x = {{(XW-NW){1'b0}}, num};
wire [XW-1:0] den_x = {{(XW-DW){1'b0}}, den};
wire sat = (den == 0) || (num_x >= (den_x << QW));

assign done = done_reg;
assign quot = q_reg;

always @(posedge clk) begin
    done_reg <= 1'b0;
    if (start) begin
        rem_reg <= num_x;
        dsh_reg <= den_x << (QW - 1);
        q_reg <= sat ? {QW{1'b1}} : {QW{1'b0}};
        cnt_reg <= QW[$clog2(QW+1)-1:0];
        busy_reg <= !sat;
        done_reg <= sat;
    end else if (busy_reg) begin
        if (rem_reg >= dsh_reg) begin
            rem_reg <= rem_reg - dsh_reg;
            q_reg <= {q_reg[QW-2:0], 1'b1};
        end else begin
            q_reg <= {q_reg[QW-2:0], 1'b0};
        end
        dsh_reg <= dsh_reg >> 1;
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
