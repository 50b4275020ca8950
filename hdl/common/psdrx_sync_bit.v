// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_sync_bit: multi-flop synchroniser for independent single-bit levels
 * (or Gray-coded vectors, where at most one bit changes per source clock).
 * Never use it for a binary multi-bit value.
 */
module psdrx_sync_bit #
(
    // number of bits (each synchronised independently)
    parameter WIDTH = 1,
    // number of flip-flop stages (>= 2)
    parameter STAGES = 2,
    // value of the stages after reset
    parameter [WIDTH-1:0] RESET_VAL = {WIDTH{1'b0}}
)
(
    input  wire             clk,
    input  wire             rst,
    input  wire [WIDTH-1:0] in,
    output wire [WIDTH-1:0] out
);

initial begin
    if (WIDTH < 1) begin
        $error("%m: WIDTH must be >= 1");
        $finish;
    end
    if (STAGES < 2) begin
        $error("%m: STAGES must be >= 2");
        $finish;
    end
end

(* ASYNC_REG = "TRUE" *)
reg [WIDTH*STAGES-1:0] sync_reg;

always @(posedge clk) begin
    if (rst) begin
        sync_reg <= {STAGES{RESET_VAL}};
    end else begin
        sync_reg <= {sync_reg[WIDTH*(STAGES-1)-1:0], in};
    end
end

assign out = sync_reg[WIDTH*STAGES-1 -: WIDTH];

endmodule

`resetall
