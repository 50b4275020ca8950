// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_tone_path: tone amplitude path for NCH channels and NBANDS tones.
 *
 *   AXI4-Stream samples (16-bit lanes, 12-bit values) -> clamp to 12 bits
 *   -> CIC decimator (ORDER, DECIM) -> SW-bit (25)
 *   -> IIR band-pass bank: NBANDS tone bands + 1 noise-reference band
 *      (band index NBANDS), NSEC normal-form second-order sections each
 *   -> sum of squares per band per channel over a sliding window of
 *      cfg_win_hops hops of cfg_hop decimated samples, double-buffered results.
 *
 * cfg_enable = 0 holds the path in a soft reset (samples are accepted and
 * dropped, tready = 1); the window parameters are latched while disabled.
 * Coefficient shadow writes and commits work in either state.
 * Flags (sticky until flags_clear): see the FLAG_* layout below.
 */
module psdrx_tone_path #
(
    // number of channels (stream lanes)
    parameter NCH = 4,
    // number of tone bands (a noise-reference band is added as band NBANDS)
    parameter NBANDS = 4,
    // biquad sections per band (band-pass order 2*NSEC)
    parameter NSEC = 2,
    // CIC decimation ratio (ADC samples per decimated sample)
    parameter DECIM = 25,
    // CIC order
    parameter CIC_ORDER = 3,
    // ADC sample width carried in the 16-bit lanes
    parameter ADC_W = 12,
    // band output width (the sum of squares input)
    parameter DW = 18,
    // filter input and state width
    parameter SW = 25,
    // coefficient width
    parameter CW = 18,
    // coefficient fraction bits
    parameter CFRAC = 16,
    // log2 of the state magnitude below which the quantiser truncates toward zero
    parameter LCT_W = 12,
    // hop register width (hop <= 2**HOP_W-1 decimated samples)
    parameter HOP_W = 12,
    // log2 of the maximum number of hops per window
    parameter KW = 5,
    // band index width (derived, do not override)
    parameter BW = $clog2(NBANDS+1),
    // channel index width (derived, do not override)
    parameter CHW = (NCH > 1) ? $clog2(NCH) : 1,
    // coefficient address width (derived, do not override)
    parameter CA_W = $clog2((NBANDS+1)*NSEC*4),
    // result width (derived, do not override)
    parameter RES_W = 2*DW - 2 + HOP_W + KW,
    // flag vector width (derived, do not override)
    parameter FLAGS_W = 3*NCH + 2
)
(
    input  wire                  clk,
    input  wire                  rst,

    // ADC sample stream: tdata = {ch[NCH-1], ..., ch[0]}, 16 bits per lane
    input  wire [16*NCH-1:0]     s_axis_tdata,
    input  wire                  s_axis_tvalid,
    output wire                  s_axis_tready,

    // control
    input  wire                  cfg_enable,
    input  wire [HOP_W-1:0]      cfg_hop,
    input  wire [KW:0]           cfg_win_hops,

    // coefficient shadow set and commit
    input  wire                  cfg_coef_we,
    input  wire [CA_W-1:0]       cfg_coef_addr,
    input  wire [CW-1:0]         cfg_coef_data,
    input  wire                  cfg_commit,
    output wire                  coef_pending,

    // results
    input  wire                  res_lock,
    input  wire [CHW+BW-1:0]     res_rd_addr,
    output wire [RES_W-1:0]      res_rd_data,
    output wire [31:0]           res_seq,
    output wire                  res_valid,

    // monitor: band-pass outputs (last section), one beat per band
    output wire                  mon_valid,
    output wire [BW-1:0]         mon_band,
    output wire                  mon_last,
    output wire [NCH*DW-1:0]     mon_data,

    // status
    output wire [FLAGS_W-1:0]    flags,
    input  wire                  flags_clear
);

localparam NBT = NBANDS + 1;

initial begin
    if (NCH < 1 || NBANDS < 1 || NSEC < 1) begin
        $error("%m: NCH, NBANDS and NSEC must be >= 1");
        $finish;
    end
    if (ADC_W < 2 || ADC_W > 16) begin
        $error("%m: ADC_W must be in 2..16");
        $finish;
    end
    if (BW != $clog2(NBANDS+1) || CA_W != $clog2((NBANDS+1)*NSEC*4) ||
        RES_W != 2*DW - 2 + HOP_W + KW || FLAGS_W != 3*NCH + 2 ||
        CHW != ((NCH > 1) ? $clog2(NCH) : 1)) begin
        $error("%m: derived parameters BW, CHW, CA_W, RES_W, FLAGS_W must not be overridden");
        $finish;
    end
end

// ---------------- path reset (rst or cfg_enable = 0) ----------------
reg path_rst_reg;
always @(posedge clk) begin
    path_rst_reg <= rst || !cfg_enable;
end

// ---------------- input clamp and CIC ----------------
wire             cic_period_last, cic_busy, cic_valid;
wire [NCH*SW-1:0] cic_data;
wire [NCH-1:0]    cic_sat;
wire             iir_ready;

wire accept_ok = !cic_period_last || (iir_ready && !cic_busy);
assign s_axis_tready = path_rst_reg ? 1'b1 : accept_ok;
wire beat = s_axis_tvalid && !path_rst_reg && accept_ok;

wire [NCH*ADC_W-1:0] lane_clamped;
wire [NCH-1:0]       lane_clip;

genvar ch;
generate
    for (ch = 0; ch < NCH; ch = ch + 1) begin : g_clamp
        psdrx_sat_shift #(
            .IN_W(16), .OUT_W(ADC_W), .SHIFT(0), .ROUND(0)
        ) clamp_inst (
            .in(s_axis_tdata[ch*16 +: 16]),
            .out(lane_clamped[ch*ADC_W +: ADC_W]),
            .sat(lane_clip[ch])
        );
    end
endgenerate

psdrx_cic_decim #(
    .NCH(NCH), .IN_W(ADC_W), .ORDER(CIC_ORDER), .DECIM(DECIM), .OUT_W(SW)
) cic_inst (
    .clk(clk), .rst(path_rst_reg),
    .in_valid(beat), .in_data(lane_clamped),
    .in_period_last(cic_period_last), .busy(cic_busy),
    .out_valid(cic_valid), .out_data(cic_data), .out_sat(cic_sat)
);

// ---------------- band-pass bank ----------------
wire              iir_valid, iir_last;
wire [BW-1:0]     iir_band;
wire [NCH*DW-1:0] iir_data;
wire [NCH-1:0]    iir_ovf;
wire              coef_addr_err;

psdrx_iir_bank #(
    .NCH(NCH), .NBT(NBT), .NSEC(NSEC), .DW(DW), .SW(SW), .CW(CW), .CFRAC(CFRAC),
    .LCT_W(LCT_W), .BW(BW), .CA_W(CA_W)
) iir_inst (
    .clk(clk), .cfg_rst(rst), .rst(path_rst_reg),
    .cfg_coef_we(cfg_coef_we), .cfg_coef_addr(cfg_coef_addr), .cfg_coef_data(cfg_coef_data),
    .cfg_commit(cfg_commit), .coef_pending(coef_pending), .coef_addr_err(coef_addr_err),
    .in_valid(cic_valid), .in_data(cic_data), .in_ready(iir_ready), .in_pending(cic_busy),
    .out_valid(iir_valid), .out_band(iir_band), .out_last(iir_last),
    .out_data(iir_data), .out_ovf(iir_ovf)
);

assign mon_valid = iir_valid;
assign mon_band = iir_band;
assign mon_last = iir_last;
assign mon_data = iir_data;

// ---------------- sum of squares ----------------
wire cfg_err;

psdrx_sumsq #(
    .NCH(NCH), .NBT(NBT), .BW(BW), .DW(DW), .HOP_W(HOP_W), .KW(KW), .CHW(CHW)
) sumsq_inst (
    .clk(clk), .rst(path_rst_reg),
    .cfg_hop(cfg_hop), .cfg_k(cfg_win_hops), .cfg_err(cfg_err),
    .in_valid(iir_valid), .in_band(iir_band), .in_last(iir_last), .in_data(iir_data),
    .res_lock(res_lock), .res_rd_addr(res_rd_addr), .res_rd_data(res_rd_data),
    .res_seq(res_seq), .res_valid(res_valid)
);

// ---------------- sticky flags ----------------
// [NCH-1:0] input lane outside ADC_W bits (clamped), [2NCH-1:NCH] CIC output
// saturated, [3NCH-1:2NCH] biquad clamp, [3NCH] coefficient address out of range,
// [3NCH+1] window configuration out of range (clamped)
reg [FLAGS_W-1:0] flags_reg;
wire [NCH-1:0] clip_now = beat ? lane_clip : {NCH{1'b0}};

always @(posedge clk) begin
    if (rst || flags_clear) begin
        flags_reg <= {FLAGS_W{1'b0}};
    end else begin
        flags_reg <= flags_reg | {cfg_err && !path_rst_reg, coef_addr_err, iir_ovf, cic_sat, clip_now};
    end
end

assign flags = flags_reg;

endmodule

`resetall
