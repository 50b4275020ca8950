// SPDX-License-Identifier: MIT
/*
 * psdrx_snap_ram_formal: formal harness of psdrx_snap_ram (read by yosys with
 * read_verilog -formal; not part of the design). IDX_W = 1: three banks of two words.
 *
 * The producer and the reader are free (any wr_en / wr_idx / wr_commit / clear / rd_en /
 * rd_latch / rd_idx each cycle), under the producer's contract: it writes every word of
 * a set before (or with) the commit, and each word it writes carries the number of its
 * set and its index, wr_data = {set number (24 bits), 8-bit index}; sets are numbered
 * 1, 2, ... from reset. The harness keeps the number of the published and of the latched
 * set (0 = none) from port observations and asserts that every read returns exactly the
 * word of the set it must come from: a latch read (rd_latch) the newest published set, any
 * other read the latched set, 0 when there is none; so a reader never sees a mixed set,
 * whatever the producer does meanwhile (any number of commits and clears).
 * The bank invariant itself (W is never P nor L) is asserted inside psdrx_snap_ram under
 * `ifdef FORMAL` on its bank registers.
 *
 * With `define SNAP_BANKS_ONLY only that bank invariant is checked (the prove job: it is
 * inductive on its own, the data check needs the memory contents and is run bounded).
 */

`resetall
`timescale 1ns / 1ps
`default_nettype none

module psdrx_snap_ram_formal #
(
    // word-index width inside one bank
    parameter IDX_W = 1
)
(
    input  wire             clk,
    input  wire             rst,
    input  wire             wr_en,
    input  wire [IDX_W-1:0] wr_idx,
    input  wire [31:0]      wr_data,
    input  wire             wr_commit,
    input  wire             clear,
    input  wire             rd_en,
    input  wire             rd_latch,
    input  wire [IDX_W-1:0] rd_idx
);

localparam WORDS = 1 << IDX_W;

wire [31:0] rd_data;

psdrx_snap_ram #(.IDX_W(IDX_W)) dut (
    .clk(clk),
    .rst(rst),
    .wr_en(wr_en),
    .wr_idx(wr_idx),
    .wr_data(wr_data),
    .wr_commit(wr_commit),
    .clear(clear),
    .rd_en(rd_en),
    .rd_latch(rd_latch),
    .rd_idx(rd_idx),
    .rd_data(rd_data)
);

reg              f_past_valid = 1'b0;
reg [23:0]       set_no;          // number of the set being written
reg [WORDS-1:0]  written;         // words of that set written so far
reg [23:0]       pub_set, lat_set;  // published / latched set, 0 = none
reg [31:0]       exp_data;        // what the last read must return
reg              exp_valid;

wire [WORDS-1:0] written_now = written | (wr_en ? ({{(WORDS-1){1'b0}}, 1'b1} << wr_idx) : {WORDS{1'b0}});
wire [23:0]      rd_set = rd_latch ? pub_set : lat_set;

always @(posedge clk) begin
    f_past_valid <= 1'b1;
    if (rst) begin
        set_no <= 24'd1;
        written <= {WORDS{1'b0}};
        pub_set <= 24'd0;
        lat_set <= 24'd0;
        exp_valid <= 1'b0;
    end else begin
        written <= wr_commit ? {WORDS{1'b0}} : written_now;
        if (wr_commit) set_no <= set_no + 24'd1;
        if (rd_en && rd_latch) lat_set <= pub_set;
        if (clear) begin
            pub_set <= 24'd0;
            lat_set <= 24'd0;
        end
        if (wr_commit) pub_set <= set_no;
        if (rd_en) begin
            exp_valid <= 1'b1;
            exp_data <= rd_set == 24'd0 ? 32'd0 : {rd_set, {(8-IDX_W){1'b0}}, rd_idx};
        end
    end
end

// producer contract
always @* begin
    if (!f_past_valid) assume(rst);
    if (wr_en) assume(wr_data == {set_no, {(8-IDX_W){1'b0}}, wr_idx});
    if (wr_commit && !rst) assume(written_now == {WORDS{1'b1}});
end

`ifndef SNAP_BANKS_ONLY
always @* begin
    if (f_past_valid && !rst && exp_valid) assert(rd_data == exp_data);
end
`endif

// reachability: a reader holds a set while the producer publishes two more, then reads
// a word of the held set
reg [1:0] commits_while_held;
always @(posedge clk) begin
    if (rst || (rd_en && rd_latch)) begin
        commits_while_held <= 2'd0;
    end else if (wr_commit && commits_while_held != 2'd3) begin
        commits_while_held <= commits_while_held + 2'd1;
    end
    if (f_past_valid && !rst) begin
        cover(exp_valid && lat_set != 24'd0 && commits_while_held >= 2'd2
              && $past(rd_en && !rd_latch));
    end
end

endmodule

`resetall
