// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_sumsq: sliding-window sum of squares per band per lane.
 *
 * Input: one beat per band per decimated sample (from psdrx_iir_bank), bands in
 * order 0..NBT-1, in_last on the last band. For every (lane, band) it sums y**2
 * over a hop of HOP decimated samples, keeps the last K hop sums in a ring and
 * publishes the window sum W = sum of the last K hop sums (exact integers:
 * W += new_hop - hop_from_K_ago) after every hop once K hops have been seen.
 *
 * Results are double-buffered: a set is written into the back buffer, then the
 * buffers swap at once, res_seq (32 bits, number of sets completed since start,
 * stored with each buffer) moves and res_valid pulses. While res_lock is high
 * the front buffer does not change (new sets keep landing in the back buffer;
 * the newest complete one is shown when the lock drops), so a reader holding
 * the lock never mixes two windows.
 *
 * Lanes are time-shared: a beat is latched and processed as SER items in the next
 * SER cycles, item g covering the G = NCH/SER lanes ch = l*SER + g (l = 0 .. G-1) with
 * G parallel lane units (SER = 4 when NCH is a multiple of 4, else 2 or 1). The band
 * beats of psdrx_iir_bank are 6 cycles apart, so SER <= 4 items always finish before the
 * next beat; every (lane, band) memory word is touched once per decimated sample.
 *
 * Read port: res_rd_addr = {lane, band} (band field BW bits) -> res_rd_data two
 * cycles later. Widths: hop sums 2*DW-2+HOP_W bits, window sums RES_W =
 * 2*DW-2+HOP_W+KW bits; neither can overflow by construction.
 *
 * cfg_hop (1 .. 2**HOP_W-1) and cfg_k (1 .. 2**KW) are latched during rst;
 * illegal values are clamped into range and cfg_err is set (level, until rst).
 */
module psdrx_sumsq #
(
    // number of lanes (channels)
    parameter NCH = 4,
    // number of bands
    parameter NBT = 5,
    // band index width
    parameter BW = 3,
    // input width (signed)
    parameter DW = 18,
    // hop length register width (hop <= 2**HOP_W-1 decimated samples)
    parameter HOP_W = 12,
    // log2 of the maximum number of hops per window (K <= 2**KW)
    parameter KW = 5,
    // lane index width of the read address
    parameter CHW = 2
)
(
    input  wire                      clk,
    input  wire                      rst,

    input  wire [HOP_W-1:0]          cfg_hop,
    input  wire [KW:0]               cfg_k,
    output wire                      cfg_err,

    input  wire                      in_valid,
    input  wire [BW-1:0]             in_band,
    input  wire                      in_last,
    input  wire [NCH*DW-1:0]         in_data,

    input  wire                      res_lock,
    input  wire [CHW+BW-1:0]         res_rd_addr,
    output wire [2*DW-2+HOP_W+KW-1:0] res_rd_data,
    output wire [31:0]               res_seq,
    output wire                      res_valid
);

localparam SQ_W = 2*DW - 1;
localparam PART_W = 2*DW - 2 + HOP_W;
localparam RES_W = PART_W + KW;
localparam KMAX = 1 << KW;
// lane time-sharing: SER items per beat, G lanes per item
localparam SER = (NCH % 4 == 0) ? 4 : (NCH % 2 == 0) ? 2 : 1;
localparam G = NCH / SER;
localparam GW = (SER > 1) ? $clog2(SER) : 1;
localparam LW = (G > 1) ? $clog2(G) : 1;

initial begin
    if (NCH < 1 || NBT < 1) begin
        $error("%m: NCH and NBT must be >= 1");
        $finish;
    end
    if ((1 << BW) < NBT || (1 << CHW) < NCH) begin
        $error("%m: BW or CHW too small");
        $finish;
    end
    if (HOP_W < 1 || KW < 1 || KW > 8) begin
        $error("%m: HOP_W must be >= 1 and KW in 1..8");
        $finish;
    end
end

// ---------------- configuration (latched in rst) ----------------
reg [HOP_W-1:0] hop_reg;
reg [KW:0]      k_reg;
reg             cfg_err_reg;

assign cfg_err = cfg_err_reg;

// ---------------- per-sample control ----------------
reg [HOP_W-1:0] hop_cnt_reg;
reg [KW:0]      fill_reg;
reg [KW:0]      slot_reg;
reg             front_reg;
reg             flip_pending_reg;
reg             pub_inflight_reg;
reg [31:0]      seq_reg;
reg [31:0]      buf_seq_reg [0:1];
reg             res_valid_reg;

wire hop_start = hop_cnt_reg == {HOP_W{1'b0}};
wire hop_end = hop_cnt_reg == hop_reg - 1'b1;
wire win_full = fill_reg == k_reg;
wire win_first = fill_reg == {(KW+1){1'b0}};
wire publish = hop_end && (fill_reg >= k_reg - 1'b1);

// stage A / B / C control
reg          a_valid_reg, a_last_reg, a_hop_start_reg, a_hop_end_reg, a_full_reg, a_first_reg, a_pub_reg;
reg [BW-1:0] a_band_reg;
reg          b_valid_reg, b_last_reg, b_hop_end_reg, b_pub_reg;
reg [BW-1:0] b_band_reg;

// beat latch and item issue
reg  [NCH*DW-1:0] beat_data_reg;
reg  [BW-1:0]     beat_band_reg;
reg               beat_last_reg;
reg               it_active_reg;
reg  [GW-1:0]     it_g_reg;
wire              it_valid = it_active_reg;
wire              it_glast = {{(32-GW){1'b0}}, it_g_reg} == SER - 1;
wire              it_last = beat_last_reg && it_glast;

wire [GW+KW+BW-1:0] ring_addr = {it_g_reg, slot_reg[KW-1:0], beat_band_reg};
reg  [GW-1:0] a_g_reg, b_g_reg;

always @(posedge clk) begin
    if (rst) begin
        if (cfg_hop == {HOP_W{1'b0}}) begin
            hop_reg <= {{(HOP_W-1){1'b0}}, 1'b1};
        end else begin
            hop_reg <= cfg_hop;
        end
        if (cfg_k == {(KW+1){1'b0}}) begin
            k_reg <= {{KW{1'b0}}, 1'b1};
        end else if (cfg_k > KMAX) begin
            k_reg <= KMAX;
        end else begin
            k_reg <= cfg_k;
        end
        cfg_err_reg <= (cfg_hop == {HOP_W{1'b0}}) || (cfg_k == {(KW+1){1'b0}}) || (cfg_k > KMAX);
        hop_cnt_reg <= {HOP_W{1'b0}};
        fill_reg <= {(KW+1){1'b0}};
        slot_reg <= {(KW+1){1'b0}};
        front_reg <= 1'b0;
        flip_pending_reg <= 1'b0;
        pub_inflight_reg <= 1'b0;
        seq_reg <= 32'd0;
        buf_seq_reg[0] <= 32'd0;
        buf_seq_reg[1] <= 32'd0;
        res_valid_reg <= 1'b0;
        a_valid_reg <= 1'b0;
        b_valid_reg <= 1'b0;
        it_active_reg <= 1'b0;
        it_g_reg <= {GW{1'b0}};
    end else begin
        res_valid_reg <= 1'b0;
        a_valid_reg <= it_valid;
        b_valid_reg <= a_valid_reg;
        if (in_valid) begin
            it_active_reg <= 1'b1;
            it_g_reg <= {GW{1'b0}};
        end else if (it_active_reg) begin
            if (it_glast) begin
                it_active_reg <= 1'b0;
            end else begin
                it_g_reg <= it_g_reg + 1'b1;
            end
        end
        if (it_valid && publish) begin
            pub_inflight_reg <= 1'b1;
        end
        // end of a sample: advance hop / ring counters
        if (b_valid_reg && b_last_reg) begin
            if (b_hop_end_reg) begin
                hop_cnt_reg <= {HOP_W{1'b0}};
                slot_reg <= (slot_reg == k_reg - 1'b1) ? {(KW+1){1'b0}} : slot_reg + 1'b1;
                if (!win_full) begin
                    fill_reg <= fill_reg + 1'b1;
                end
            end else begin
                hop_cnt_reg <= hop_cnt_reg + 1'b1;
            end
            if (b_pub_reg) begin
                seq_reg <= seq_reg + 32'd1;
                buf_seq_reg[!front_reg] <= seq_reg + 32'd1;
                pub_inflight_reg <= 1'b0;
                flip_pending_reg <= 1'b1;
            end
        end
        // swap buffers when a complete set waits and no reader holds the lock
        if (flip_pending_reg && !res_lock && !pub_inflight_reg && !(b_valid_reg && b_last_reg && b_pub_reg)) begin
            front_reg <= !front_reg;
            flip_pending_reg <= 1'b0;
            res_valid_reg <= 1'b1;
        end
    end
    if (in_valid) begin
        beat_data_reg <= in_data;
        beat_band_reg <= in_band;
        beat_last_reg <= in_last;
    end
    a_band_reg <= beat_band_reg;
    a_last_reg <= it_last;
    a_g_reg <= it_g_reg;
    b_g_reg <= a_g_reg;
    a_hop_start_reg <= hop_start;
    a_hop_end_reg <= hop_end;
    a_full_reg <= win_full;
    a_first_reg <= win_first;
    a_pub_reg <= publish;
    b_band_reg <= a_band_reg;
    b_last_reg <= a_last_reg;
    b_hop_end_reg <= a_hop_end_reg;
    b_pub_reg <= a_pub_reg;
end

assign res_seq = buf_seq_reg[front_reg];
assign res_valid = res_valid_reg;

// ---------------- lane units ----------------
wire [G*RES_W-1:0]   unit_rd_data;
reg  [LW-1:0]        rd_l_reg;
reg  [RES_W-1:0]     res_rd_data_reg;
// read address lane ch = l*SER + g
wire [31:0]          rd_ch = {{(32-CHW){1'b0}}, res_rd_addr[CHW+BW-1:BW]};
/* verilator lint_off UNUSEDSIGNAL */
wire [31:0]          rd_g = rd_ch % SER;
wire [31:0]          rd_l = rd_ch / SER;
/* verilator lint_on UNUSEDSIGNAL */

genvar un;
generate
    for (un = 0; un < G; un = un + 1) begin : g_lane
        reg  [PART_W-1:0] hop_mem  [0:(1<<(GW+BW))-1];
        reg  [RES_W-1:0]  win_mem  [0:(1<<(GW+BW))-1];
        reg  [PART_W-1:0] ring_mem [0:(1<<(GW+KW+BW))-1];
        reg  [RES_W-1:0]  res_mem  [0:(1<<(1+GW+BW))-1];
        reg  [SQ_W-1:0]   a_sq_reg;
        reg  [PART_W-1:0] a_hop_reg;
        reg  [RES_W-1:0]  a_win_reg;
        reg  [PART_W-1:0] a_ring_reg;
        reg  [PART_W-1:0] b_part_reg;
        reg  [RES_W-1:0]  b_win_reg;
        reg  [PART_W-1:0] b_ring_reg;
        reg  [GW+KW+BW-1:0] b_ring_addr_reg, a_ring_addr_reg;
        reg  [RES_W-1:0]  rd_reg;
        // lane l*SER + g of the latched beat
        reg  signed [DW-1:0] y;
        integer gi;
        always @* begin
            y = beat_data_reg[(un*SER)*DW +: DW];
            for (gi = 1; gi < SER; gi = gi + 1) begin
                if ({{(32-GW){1'b0}}, it_g_reg} == gi) begin
                    y = beat_data_reg[(un*SER + gi)*DW +: DW];
                end
            end
        end
        /* verilator lint_off UNUSEDSIGNAL */
        wire signed [2*DW-1:0] y_sq = y * y;
        /* verilator lint_on UNUSEDSIGNAL */
        wire [RES_W-1:0] win_new = b_win_reg + {{KW{1'b0}}, b_part_reg} - {{KW{1'b0}}, b_ring_reg};

        always @(posedge clk) begin
            // stage A: square, read the three memories
            a_sq_reg <= y_sq[SQ_W-1:0];
            a_hop_reg <= hop_mem[{it_g_reg, beat_band_reg}];
            a_win_reg <= win_mem[{it_g_reg, beat_band_reg}];
            a_ring_reg <= ring_mem[ring_addr];
            a_ring_addr_reg <= ring_addr;
            // stage B: new hop partial, window base, value leaving the window
            b_part_reg <= (a_hop_start_reg ? {PART_W{1'b0}} : a_hop_reg) + {{(PART_W-SQ_W){1'b0}}, a_sq_reg};
            b_win_reg <= a_first_reg ? {RES_W{1'b0}} : a_win_reg;
            b_ring_reg <= a_full_reg ? a_ring_reg : {PART_W{1'b0}};
            b_ring_addr_reg <= a_ring_addr_reg;
            // stage C: write back
            if (b_valid_reg) begin
                if (b_hop_end_reg) begin
                    win_mem[{b_g_reg, b_band_reg}] <= win_new;
                    ring_mem[b_ring_addr_reg] <= b_part_reg;
                    if (b_pub_reg) begin
                        res_mem[{!front_reg, b_g_reg, b_band_reg}] <= win_new;
                    end
                end else begin
                    hop_mem[{b_g_reg, b_band_reg}] <= b_part_reg;
                end
            end
            // read port (front buffer)
            rd_reg <= res_mem[{front_reg, rd_g[GW-1:0], res_rd_addr[BW-1:0]}];
        end

        assign unit_rd_data[un*RES_W +: RES_W] = rd_reg;
    end
endgenerate

always @(posedge clk) begin
    rd_l_reg <= rd_l[LW-1:0];
    res_rd_data_reg <= unit_rd_data[rd_l_reg*RES_W +: RES_W];
end

assign res_rd_data = res_rd_data_reg;

endmodule

`resetall
