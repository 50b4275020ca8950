/*
 * psdrx_snapshot: capture-on-read buffer of one result area.
 *
 * pub_set is the result set the block currently publishes, word k at [32*k +: 32], word 0
 * being its sequence counter (the block changes the whole vector in one cycle). A read of
 * word 0 (rd_en with rd_addr == 0) returns the live sequence counter and, in the same
 * cycle, latches every word of pub_set into the read buffer; reads of words 1 .. NWORDS-1
 * return the buffer. So all words read after SEQ belong to the set numbered SEQ, even if
 * the block publishes new sets meanwhile. rd_data is registered: valid one cycle after
 * rd_en. Words at or above NWORDS read as 0.
 */

`resetall
`timescale 1ns / 1ps
`default_nettype none

module psdrx_snapshot #
(
    // number of 32-bit words in the area (word 0 = sequence counter), 2 .. 2**ADDR_BITS
    parameter NWORDS = 64,
    // width of the word index
    parameter ADDR_BITS = 6
)
(
    input  wire                   clk,
    input  wire                   rst,

    /*
     * Published result set
     */
    input  wire [32*NWORDS-1:0]   pub_set,

    /*
     * Read port
     */
    input  wire                   rd_en,
    input  wire [ADDR_BITS-1:0]   rd_addr,
    output wire [31:0]            rd_data
);

initial begin
    if (NWORDS < 2 || NWORDS > (1 << ADDR_BITS)) begin
        $error("Error: NWORDS must be 2 .. 2**ADDR_BITS (instance %m)");
        $finish;
    end
end

reg [32*NWORDS-1:0] buf_reg;
reg [31:0]          rd_data_reg;

always @(posedge clk) begin
    if (rd_en && rd_addr == {ADDR_BITS{1'b0}}) begin
        buf_reg <= pub_set;
    end
    if (rst) begin
        rd_data_reg <= 32'd0;
    end else if (rd_en) begin
        if (rd_addr == {ADDR_BITS{1'b0}}) begin
            rd_data_reg <= pub_set[31:0];
        end else if ({{(32-ADDR_BITS){1'b0}}, rd_addr} < NWORDS) begin
            rd_data_reg <= buf_reg[32*rd_addr +: 32];
        end else begin
            rd_data_reg <= 32'd0;
        end
    end
end

assign rd_data = rd_data_reg;

endmodule

`resetall
