// SPDX-License-Identifier: MIT
/*
 * psdrx_async_fifo_formal: formal harness of psdrx_async_fifo (read by yosys with
 * read_verilog -formal; not part of the design). The model is built with clk2fflogic:
 * one formal step is one tick of a global clock and s_clk and m_clk are free inputs, so
 * each may rise in any step: every frequency ratio and phase of the two clocks.
 *
 * Environment: both resets held until each domain has seen a reset edge (the FIFO's rule:
 * the resets overlap), then released; s_valid, s_data and m_ready free.
 *
 * Observer (ports only): the words accepted (s_valid && s_ready at s_clk) and handed over
 * (m_valid && m_ready at m_clk) are counted modulo 2^(ADDR_W+1), and one accepted word,
 * chosen freely by the solver (any word of any run), is followed with its index and data.
 * Asserted in every step after the reset:
 *   - no overflow: never more words inside than the 2^ADDR_W RAM words + the output
 *     register (counts move by one, so an overflow shows as a count past that bound);
 *   - no underflow: m_valid only while a word is inside;
 *   - order and integrity: the followed word is still inside until it is handed over, and
 *     the word presented when the handed-over count reaches its index is that word with
 *     its data (no word lost, duplicated, reordered or corrupted);
 *   - the pointers that cross the clock domains change at most one bit per step.
 *
 * Inductive invariants over the FIFO's internal state (wires f_* below without a driver,
 * connected by sim/formal/formal.py to the named flattened signals after `flatten`): the
 * Gray pointers are the Gray codes of the binary ones; the observer's counts are the
 * pointers; each synchroniser stage holds an older pointer than the next one towards its
 * source (the write side sees a read pointer at or behind the real one, the read side a
 * write pointer at or behind the real one); the full flag is never low while the write
 * side's view of the FIFO is full; the followed word sits in its RAM word while it is
 * inside and not yet in the output register. With them the properties are proven by
 * k-induction (formal.py job fifo_prove).
 */

`resetall
`timescale 1ns / 1ps
`default_nettype none

module psdrx_async_fifo_formal #
(
    // data width in bits
    parameter WIDTH = 1,
    // log2 of the depth
    parameter ADDR_W = 2
)
(
    input  wire             s_clk,
    input  wire             s_rst,
    input  wire [WIDTH-1:0] s_data,
    input  wire             s_valid,
    input  wire             m_clk,
    input  wire             m_rst,
    input  wire             m_ready,
    // which accepted word the observer follows (sampled at s_clk like the data)
    input  wire             f_choose
);

localparam PW = ADDR_W + 1;
localparam [PW-1:0] DEPTH = 1 << ADDR_W;
localparam [PW-1:0] CAP = DEPTH + 1;

wire             s_ready, m_valid;
wire [WIDTH-1:0] m_data;

psdrx_async_fifo #(.WIDTH(WIDTH), .ADDR_W(ADDR_W)) dut (
    .s_clk(s_clk),
    .s_rst(s_rst),
    .s_data(s_data),
    .s_valid(s_valid),
    .s_ready(s_ready),
    .m_clk(m_clk),
    .m_rst(m_rst),
    .m_data(m_data),
    .m_valid(m_valid),
    .m_ready(m_ready)
);

// ------------------------------------------------------------------ internal probes
// (connected by formal.py: probe name -> flattened signal of dut)
(* keep *) wire [PW-1:0]       f_wr_bin;     // dut.wr_bin_reg
(* keep *) wire [PW-1:0]       f_wr_gray;    // dut.wr_gray_reg
(* keep *) wire                f_full;       // dut.full_reg
(* keep *) wire [PW-1:0]       f_rd_bin;     // dut.rd_bin_reg
(* keep *) wire [PW-1:0]       f_rd_gray;    // dut.rd_gray_reg
(* keep *) wire [2*PW-1:0]     f_r2w;        // dut.rd2wr_sync.sync_reg {out, stage 1}
(* keep *) wire [2*PW-1:0]     f_w2r;        // dut.wr2rd_sync.sync_reg {out, stage 1}
(* keep *) wire [WIDTH-1:0]    f_mem0, f_mem1, f_mem2, f_mem3;   // dut.mem[0..3]

// binary bit i = XOR of the Gray bits i .. PW-1
function [PW-1:0] g2b;
    input [PW-1:0] g;
    integer i;
    begin
        for (i = 0; i < PW; i = i + 1) g2b[i] = ^(g >> i);
    end
endfunction

function [PW-1:0] b2g;
    input [PW-1:0] b;
    begin
        b2g = b ^ (b >> 1);
    end
endfunction

// ------------------------------------------------------------------ environment
(* gclk *) reg f_gclk;

reg s_rst_seen = 1'b0, m_rst_seen = 1'b0, f_released = 1'b0;
always @(posedge s_clk) if (s_rst) s_rst_seen <= 1'b1;
always @(posedge m_clk) if (m_rst) m_rst_seen <= 1'b1;
always @(posedge f_gclk) if (s_rst_seen && m_rst_seen) f_released <= 1'b1;

always @* begin
    if (!f_released) assume(s_rst && m_rst);
    else assume(!s_rst && !m_rst);
end

// ------------------------------------------------------------------ observer
reg [PW-1:0]    wr_cnt, rd_cnt;     // words accepted / handed over, modulo 2^PW
reg             pick_in;            // the followed word has been accepted ...
reg             pick_out;           // ... and handed over
reg [PW-1:0]    pick_idx;
reg [WIDTH-1:0] pick_data;

always @(posedge s_clk) begin
    if (s_rst) begin
        wr_cnt <= {PW{1'b0}};
        pick_in <= 1'b0;
    end else if (s_valid && s_ready) begin
        wr_cnt <= wr_cnt + 1'b1;
        if (!pick_in && f_choose) begin
            pick_in <= 1'b1;
            pick_idx <= wr_cnt;
            pick_data <= s_data;
        end
    end
end

always @(posedge m_clk) begin
    if (m_rst) begin
        rd_cnt <= {PW{1'b0}};
        pick_out <= 1'b0;
    end else if (m_valid && m_ready) begin
        rd_cnt <= rd_cnt + 1'b1;
        if (pick_in && !pick_out && rd_cnt == pick_idx) pick_out <= 1'b1;
    end
end

wire [PW-1:0] inside = wr_cnt - rd_cnt;
wire          pick_live = pick_in && !pick_out;

// ------------------------------------------------------------------ properties
always @* begin
    if (f_released) begin
        // no overflow, no underflow
        assert(inside <= CAP);
        if (m_valid) assert(inside != {PW{1'b0}});
        // order and integrity of the followed word
        if (pick_live) assert(pick_idx - rd_cnt < inside);
        if (pick_live && m_valid && rd_cnt == pick_idx) assert(m_data == pick_data);
    end
end

// the pointers that cross the clock domains change at most one bit per step (Gray): a
// synchroniser never samples a half-changed pointer as a third value
reg [PW-1:0] wr_gray_q, rd_gray_q;
reg          released_q = 1'b0;
always @(posedge f_gclk) begin
    wr_gray_q <= f_wr_gray;
    rd_gray_q <= f_rd_gray;
    released_q <= f_released;
end
wire [PW-1:0] wr_gray_d = f_wr_gray ^ wr_gray_q, rd_gray_d = f_rd_gray ^ rd_gray_q;
always @* begin
    if (f_released && released_q) begin
        assert((wr_gray_d & (wr_gray_d - 1'b1)) == {PW{1'b0}});
        assert((rd_gray_d & (rd_gray_d - 1'b1)) == {PW{1'b0}});
    end
end

// ------------------------------------------------------------------ inductive invariants
wire [PW-1:0] rs_out = g2b(f_r2w[2*PW-1:PW]), rs_1 = g2b(f_r2w[PW-1:0]);
wire [PW-1:0] ws_out = g2b(f_w2r[2*PW-1:PW]), ws_1 = g2b(f_w2r[PW-1:0]);
wire [PW-1:0] occ = f_wr_bin - f_rd_bin;
reg  [WIDTH-1:0] f_pick_word;
always @* begin
    case (pick_idx[ADDR_W-1:0])
        2'd0: f_pick_word = f_mem0;
        2'd1: f_pick_word = f_mem1;
        2'd2: f_pick_word = f_mem2;
        default: f_pick_word = f_mem3;
    endcase
end

always @* begin
    if (f_released) begin
        assert(f_wr_gray == b2g(f_wr_bin));
        assert(f_rd_gray == b2g(f_rd_bin));
        assert(wr_cnt == f_wr_bin);
        assert(rd_cnt + {{(PW-1){1'b0}}, m_valid} == f_rd_bin);
        // synchroniser stages: rs_out <= rs_1 <= rd pointer <= wr pointer (read side
        // view on the write side), rd pointer <= ws_out <= ws_1 <= wr pointer
        assert(occ <= DEPTH);
        assert(f_wr_bin - rs_1 >= occ);
        assert(f_wr_bin - rs_out >= f_wr_bin - rs_1);
        assert(f_wr_bin - rs_out <= DEPTH);
        assert(ws_1 - f_rd_bin <= occ);
        assert(ws_out - f_rd_bin <= ws_1 - f_rd_bin);
        // the full flag is high whenever the write side's view is full
        if (!f_full) assert(f_wr_bin - rs_out < DEPTH);
        // the followed word in its RAM word until the read side takes it
        if (pick_live && pick_idx - f_rd_bin < occ) assert(f_pick_word == pick_data);
    end else begin
        // in reset, once a domain has seen its reset edge, its side is cleared
        if (s_rst_seen) begin
            assert(f_wr_bin == {PW{1'b0}} && f_wr_gray == {PW{1'b0}} && !f_full);
            assert(f_r2w == {2*PW{1'b0}} && wr_cnt == {PW{1'b0}} && !pick_in);
        end
        if (m_rst_seen) begin
            assert(f_rd_bin == {PW{1'b0}} && f_rd_gray == {PW{1'b0}} && !m_valid);
            assert(f_w2r == {2*PW{1'b0}} && rd_cnt == {PW{1'b0}} && !pick_out);
        end
    end
end

// ------------------------------------------------------------------ reachability
// full to capacity, and the followed word handed over after it went through a full FIFO
reg was_full = 1'b0;
always @(posedge f_gclk) if (f_released && inside == CAP) was_full <= 1'b1;
always @* begin
    if (f_released) begin
        cover(inside == CAP && !s_ready);
        cover(was_full && pick_live && m_valid && m_ready && rd_cnt == pick_idx
              && pick_idx == CAP);
    end
end

endmodule

`resetall
