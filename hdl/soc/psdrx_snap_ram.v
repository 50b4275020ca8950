// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_snap_ram: capture-on-read result snapshot of one register area, in RAM.
 *
 * Three banks of 2^IDX_W words of 32 bits (one RAM of 3 * 2^IDX_W words, sync read):
 *   - the writer bank W: a producer streams a result set into it, one word per cycle
 *     (wr_en, wr_idx, wr_data), in any order, then pulses wr_commit (it may coincide with
 *     the last word);
 *   - the published bank P: the newest complete set; wr_commit makes W the new P;
 *   - the latched bank L: the set a reader is looking at. A read with rd_latch = 1 (the
 *     area's SEQ word) reads from P and latches P as L in the same cycle; every other read
 *     returns words of L.
 * Invariant: W is never P nor L, so a set is never written while it can be read and a
 * reader sees only whole sets. At a commit the writer takes the one bank that is neither
 * the new P nor the (possibly just re-latched) L, so a producer may publish any number of
 * sets while a reader holds L; a set streamed without a commit is simply overwritten by the
 * next one.
 * Until the first commit after reset or clear P holds no set, and until a latch of a
 * published set L holds none: such reads return 0 (clear also forgets L, a commit in the
 * same cycle wins for P). rd_data follows rd_en by one cycle and holds until the
 * next rd_en.
 */
module psdrx_snap_ram #
(
    // word-index width inside one bank (bank size 2^IDX_W words)
    parameter IDX_W = 7
)
(
    input  wire                  clk,
    input  wire                  rst,

    /*
     * Producer: one word per cycle into the writer bank, commit = publish the set
     */
    input  wire                  wr_en,
    input  wire [IDX_W-1:0]      wr_idx,
    input  wire [31:0]           wr_data,
    input  wire                  wr_commit,
    // forget every set (reads return 0 until the next commit)
    input  wire                  clear,

    /*
     * Reader (register bus side)
     */
    input  wire                  rd_en,
    input  wire                  rd_latch,
    input  wire [IDX_W-1:0]      rd_idx,
    output wire [31:0]           rd_data
);

initial begin
    if (IDX_W < 1 || IDX_W > 10) begin
        $error("%m: IDX_W must be 1 .. 10");
        $finish;
    end
end

localparam DEPTH = 3 << IDX_W;

reg [31:0] mem [0:DEPTH-1];

reg [1:0]  wr_bank_reg, pub_bank_reg, lat_bank_reg;
reg        pub_have_reg, lat_have_reg;
reg [31:0] rd_data_reg;

// the bank the reader sees in this cycle
wire [1:0] rd_bank = rd_latch ? pub_bank_reg : lat_bank_reg;
wire       rd_have = rd_latch ? pub_have_reg : lat_have_reg;
// L after this cycle, and the free bank for the writer after a commit (banks 0, 1, 2:
// the one that is neither the committed bank nor the new L; they always differ)
wire [1:0] lat_next = (rd_en && rd_latch) ? pub_bank_reg : lat_bank_reg;
wire [1:0] free_bank = 2'd3 - wr_bank_reg - lat_next;

integer i;
initial begin
    // no set: the RAM starts cleared (FPGA configuration and simulation alike)
    for (i = 0; i < DEPTH; i = i + 1) begin
        mem[i] = 32'd0;
    end
end

always @(posedge clk) begin
    if (wr_en) begin
        mem[{wr_bank_reg, wr_idx}] <= wr_data;
    end
end

always @(posedge clk) begin
    if (rd_en) begin
        if (!rd_have) begin
            rd_data_reg <= 32'd0;
        end else begin
            rd_data_reg <= mem[{rd_bank, rd_idx}];
        end
    end
end

always @(posedge clk) begin
    if (rst) begin
        wr_bank_reg <= 2'd0;
        pub_bank_reg <= 2'd1;
        lat_bank_reg <= 2'd2;
        pub_have_reg <= 1'b0;
        lat_have_reg <= 1'b0;
    end else begin
        if (rd_en && rd_latch) begin
            lat_bank_reg <= pub_bank_reg;
            lat_have_reg <= pub_have_reg;
        end
        if (clear) begin
            pub_have_reg <= 1'b0;
            lat_have_reg <= 1'b0;
        end
        if (wr_commit) begin
            pub_bank_reg <= wr_bank_reg;
            pub_have_reg <= 1'b1;
            wr_bank_reg <= free_bank;
        end
    end
end

assign rd_data = rd_data_reg;

`ifdef FORMAL
// The bank invariant, checked by the formal harness (sim/formal, make formal): from the
// first reset on, the banks are 0..2 and W is neither P nor L.
reg f_reset_seen = 1'b0;
always @(posedge clk) begin
    if (rst) f_reset_seen <= 1'b1;
end
always @* begin
    if (f_reset_seen) begin
        assert(wr_bank_reg != 2'd3 && pub_bank_reg != 2'd3 && lat_bank_reg != 2'd3);
        assert(wr_bank_reg != pub_bank_reg);
        assert(wr_bank_reg != lat_bank_reg);
    end
end
`endif

endmodule

`resetall
