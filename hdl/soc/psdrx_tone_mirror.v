// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_tone_mirror: streams each result set the tone path publishes (read port behind a
 * lock, psdrx_tone_path) into the TONE_RES snapshot RAM of the register block
 * (psdrx_ctrl tone_res_wr_*, psdrx_snap_ram), one 32-bit word per cycle.
 *
 * On every res_valid pulse of the tone path: raise res_lock (the tone path's front buffer
 * then holds still), read the NCH x NBT window sums through res_rd_addr -> res_rd_data
 * (RD_LAT cycles, one read every second cycle), write entry e = band*NCH + ch as its LO
 * word (bits 31:0) at word index WBASE + 2e and its HI word (bits 63:32, zero-extended from
 * RES_W) at WBASE + 2e + 1, then write res_seq at word 0 together with wr_commit (the
 * snapshot publishes the set atomically) and drop the lock: res_valid to wr_commit is
 * 2*NCH*NBT + RD_LAT + 4 cycles. A set published meanwhile waits behind the lock and is
 * streamed next. Words the tone path does not have (bands beyond NBT in the register
 * map) are never written and keep the RAM's cleared value 0.
 */
module psdrx_tone_mirror #
(
    // number of channels
    parameter NCH = 4,
    // number of bands including the noise-reference band
    parameter NBT = 5,
    // band field width of the tone read address ({ch, band})
    parameter BW = 3,
    // channel field width of the tone read address
    parameter CHW = 2,
    // width of one window sum
    parameter RES_W = 51,
    // read latency of the tone path's result port in cycles
    parameter RD_LAT = 2,
    // word-index width of the snapshot area
    parameter WA_W = 7,
    // word index of entry 0 LO in the snapshot area
    parameter WBASE = 64
)
(
    input  wire                  clk,
    input  wire                  rst,

    /*
     * Tone path result port
     */
    output wire                  res_lock,
    output wire [CHW+BW-1:0]     res_rd_addr,
    input  wire [RES_W-1:0]      res_rd_data,
    input  wire [31:0]           res_seq,
    input  wire                  res_valid,

    /*
     * Snapshot RAM write port (psdrx_snap_ram)
     */
    output wire                  wr_en,
    output wire [WA_W-1:0]       wr_addr,
    output wire [31:0]           wr_data,
    output wire                  wr_commit
);

localparam NENT = NCH * NBT;
localparam EW = (NENT > 1) ? $clog2(NENT) : 1;

initial begin
    if (NCH < 1 || NBT < 1) begin
        $error("%m: NCH and NBT must be >= 1");
        $finish;
    end
    if (RES_W < 33 || RES_W > 64) begin
        $error("%m: RES_W must be 33 .. 64");
        $finish;
    end
    if ((1 << BW) < NBT || (1 << CHW) < NCH) begin
        $error("%m: BW / CHW too narrow for NBT / NCH");
        $finish;
    end
    if (RD_LAT < 1 || RD_LAT > 8) begin
        $error("%m: RD_LAT must be 1 .. 8");
        $finish;
    end
    if (WBASE < 1 || WBASE + 2 * NENT > (1 << WA_W)) begin
        $error("%m: the entries must fit in words 1 .. 2^WA_W - 1");
        $finish;
    end
end

reg                  pending_reg;
reg                  busy_reg;
reg                  lock_reg;
reg                  issue_reg;
reg                  phase_reg;
reg [EW-1:0]         issue_idx_reg;
reg [CHW-1:0]        issue_ch_reg;
reg [BW-1:0]         issue_band_reg;
reg [CHW+BW-1:0]     rd_addr_reg;
reg [RD_LAT:0]       tag_valid_reg;
reg                  hi_pending_reg;
reg                  hi_last_reg;
reg [RES_W-33:0]     hi_reg;
reg [WA_W-1:0]       wr_addr_reg;
reg [31:0]           wr_data_reg;
reg                  wr_en_reg;
reg                  commit_reg;
reg                  seq_next_reg;

// entries come back in issue order: the write address just counts
wire cap_valid = tag_valid_reg[RD_LAT];
reg  [EW-1:0] cap_idx_reg;
wire cap_last = cap_valid && ({{(32-EW){1'b0}}, cap_idx_reg} == NENT - 1);
wire issue_now = issue_reg && !phase_reg;

always @(posedge clk) begin
    rd_addr_reg <= {issue_ch_reg, issue_band_reg};

    if (rst) begin
        pending_reg <= 1'b0;
        busy_reg <= 1'b0;
        lock_reg <= 1'b0;
        issue_reg <= 1'b0;
        phase_reg <= 1'b0;
        issue_idx_reg <= {EW{1'b0}};
        issue_ch_reg <= {CHW{1'b0}};
        issue_band_reg <= {BW{1'b0}};
        tag_valid_reg <= {(RD_LAT+1){1'b0}};
        cap_idx_reg <= {EW{1'b0}};
        hi_pending_reg <= 1'b0;
        hi_last_reg <= 1'b0;
        wr_en_reg <= 1'b0;
        commit_reg <= 1'b0;
        seq_next_reg <= 1'b0;
    end else begin
        wr_en_reg <= 1'b0;
        commit_reg <= 1'b0;
        tag_valid_reg <= {tag_valid_reg[RD_LAT-1:0], issue_now};
        if (res_valid) begin
            pending_reg <= 1'b1;
        end
        if (!busy_reg && pending_reg) begin
            // lock first: the front buffer may still flip at this edge, never after it
            busy_reg <= 1'b1;
            lock_reg <= 1'b1;
            pending_reg <= res_valid;
            issue_reg <= 1'b1;
            phase_reg <= 1'b0;
            issue_idx_reg <= {EW{1'b0}};
            issue_ch_reg <= {CHW{1'b0}};
            issue_band_reg <= {BW{1'b0}};
            cap_idx_reg <= {EW{1'b0}};
        end
        if (issue_reg) begin
            phase_reg <= !phase_reg;
        end
        if (issue_now) begin
            if ({{(32-EW){1'b0}}, issue_idx_reg} == NENT - 1) begin
                issue_reg <= 1'b0;
            end else begin
                issue_idx_reg <= issue_idx_reg + 1'b1;
                if ({{(32-CHW){1'b0}}, issue_ch_reg} == NCH - 1) begin
                    issue_ch_reg <= {CHW{1'b0}};
                    issue_band_reg <= issue_band_reg + 1'b1;
                end else begin
                    issue_ch_reg <= issue_ch_reg + 1'b1;
                end
            end
        end
        // capture: LO word now, HI word in the next cycle (captures are two cycles apart)
        hi_pending_reg <= cap_valid;
        hi_last_reg <= cap_last;
        if (cap_valid) begin
            wr_en_reg <= 1'b1;
            wr_addr_reg <= WBASE[WA_W-1:0] + {cap_idx_reg, 1'b0};
            wr_data_reg <= res_rd_data[31:0];
            cap_idx_reg <= cap_idx_reg + 1'b1;
        end
        if (hi_pending_reg) begin
            wr_en_reg <= 1'b1;
            wr_addr_reg <= wr_addr_reg + 1'b1;
            wr_data_reg <= {{(64-RES_W){1'b0}}, hi_reg};
        end
        seq_next_reg <= hi_pending_reg && hi_last_reg;
        if (seq_next_reg) begin
            // SEQ word with the commit: the whole set becomes visible at once
            wr_en_reg <= 1'b1;
            wr_addr_reg <= {WA_W{1'b0}};
            wr_data_reg <= res_seq;
            commit_reg <= 1'b1;
            busy_reg <= 1'b0;
            lock_reg <= 1'b0;
        end
    end
    if (cap_valid) begin
        hi_reg <= res_rd_data[RES_W-1:32];
    end
end

assign res_lock = lock_reg;
assign res_rd_addr = rd_addr_reg;
assign wr_en = wr_en_reg;
assign wr_addr = wr_addr_reg;
assign wr_data = wr_data_reg;
assign wr_commit = commit_reg;

endmodule

`resetall
