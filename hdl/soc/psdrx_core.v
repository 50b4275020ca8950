// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_core: everything of the PL behind the sample-source mux.
 *
 *   AXI4-Lite (M_AXI_GP0) -> psdrx_ctrl (register file, RAM-backed capture-on-read
 *   snapshots, irq)
 *   sample stream s_axis (ADC capture or test source, selected in psdrx_top)
 *     -> psdrx_tone_path (band-pass bank + sliding sum of squares) -> psdrx_tone_mirror
 *        (streams each set into the TONE_RES snapshot RAM)
 *     -> psdrx_gold_path (Gold correlators, all lags; streams each period's result words
 *        into the GOLD_RES snapshot RAM as it computes them)
 *   results -> TONE_RES / GOLD_RES areas, events -> IRQ_STATUS, sticky flags -> FLAGS.
 * A result event (IRQ_STATUS, STATUS.*_VALID) is raised when the set is committed, i.e.
 * when a SEQ read returns it.
 *
 * The stream is broadcast to both paths: a beat is taken when every enabled path is
 * ready (a disabled path does not hold the stream). Test-source configuration and the
 * replay write port go out to psdrx_top; the ADC's sticky conditions come in as levels.
 * Register semantics: docs/regmap.md; block diagram: docs/pl_block_diagram.md.
 */
module psdrx_core #
(
    // number of ADC channels (the register map is laid out for 4)
    parameter NCH = 4,
    // number of tone bands (1 .. 4; a noise-reference band is added)
    parameter NBANDS = 4,
    // biquad sections per band
    parameter NSEC = 2,
    // tone-path CIC decimation ratio
    parameter DECIM = 25,
    // tone-path CIC order
    parameter CIC_ORDER = 3,
    // tone hop register width (decimated samples)
    parameter HOP_W = 12,
    // log2 of the maximum number of hops per window
    parameter KW = 5,
    // tone coefficient word width
    parameter TONE_CW = 18,
    // tone coefficient fraction bits
    parameter TONE_CFRAC = 16,
    // number of Gold code slots (1 .. 4)
    parameter NSLOTS = 4,
    // largest supported Gold code degree (5, 6, 9 or 10; reported in CAPS3)
    parameter NMAX = 10,
    // ADC samples per half chip (reported in CAPS3)
    parameter SPH = 100,
    // Gold DC-estimate block length 2^DC_LOG2 samples
    parameter DC_LOG2 = 14,
    // Gold half-chip integrator right shift
    parameter FE_SHIFT = 9,
    // log2 of the replay record depth (reported in CAPS1)
    parameter REPLAY_LOG2 = 12
)
(
    input  wire                  clk,
    input  wire                  rst,

    /*
     * AXI4-Lite slave (64 KiB register window)
     */
    input  wire [15:0]           s_axil_awaddr,
    input  wire [2:0]            s_axil_awprot,
    input  wire                  s_axil_awvalid,
    output wire                  s_axil_awready,
    input  wire [31:0]           s_axil_wdata,
    input  wire [3:0]            s_axil_wstrb,
    input  wire                  s_axil_wvalid,
    output wire                  s_axil_wready,
    output wire [1:0]            s_axil_bresp,
    output wire                  s_axil_bvalid,
    input  wire                  s_axil_bready,
    input  wire [15:0]           s_axil_araddr,
    input  wire [2:0]            s_axil_arprot,
    input  wire                  s_axil_arvalid,
    output wire                  s_axil_arready,
    output wire [31:0]           s_axil_rdata,
    output wire [1:0]            s_axil_rresp,
    output wire                  s_axil_rvalid,
    input  wire                  s_axil_rready,

    /*
     * Level interrupt to IRQ_F2P[0]
     */
    output wire                  irq,

    /*
     * Sample stream: tdata = {ch[NCH-1], ..., ch[0]}, 16-bit lanes
     */
    input  wire [16*NCH-1:0]     s_axis_tdata,
    input  wire                  s_axis_tvalid,
    output wire                  s_axis_tready,

    /*
     * Sample-source control (to psdrx_top)
     */
    output wire                  src_sel,
    output wire                  adc_en,
    output wire [2:0]            tsrc_mode,
    output wire [15:0]           tsrc_rate,
    output wire [63:0]           tsrc_value,
    output wire [16:0]           replay_len,
    output wire                  replay_wr_en,
    output wire [15:0]           replay_wr_addr,
    output wire [63:0]           replay_wr_data,

    /*
     * Sample-source conditions (levels, from psdrx_top)
     */
    input  wire                  adc_sat,
    input  wire                  adc_ovf,
    input  wire                  replay_addr_err,
    output wire                  adc_flags_clear
);

// tone-path derived widths (same formulas as psdrx_tone_path)
localparam NBT = NBANDS + 1;
localparam BW = $clog2(NBANDS + 1);
localparam CHW = (NCH > 1) ? $clog2(NCH) : 1;
localparam NCOEF = NBT * NSEC * 4;
localparam CA_W = $clog2(NBT * NSEC * 4);
localparam CW = TONE_CW;
localparam DW = 18;
localparam RES_W = 2 * DW - 2 + HOP_W + KW;
localparam TFLAGS_W = 3 * NCH + 2;
// Gold magnitude width
localparam MW = 27;
// register-map capacity
localparam MAP_NCH = 4, MAP_NBT = 5, MAP_NSLOTS = 4;
localparam [7:0] COEFS_PER_BAND = NSEC * 4;

initial begin
    if (NCH != MAP_NCH) begin
        $error("%m: the register map is laid out for NCH = 4");
        $finish;
    end
    if (NBANDS < 1 || NBT > MAP_NBT) begin
        $error("%m: NBANDS must be 1 .. 4");
        $finish;
    end
    if (NSLOTS < 1 || NSLOTS > MAP_NSLOTS) begin
        $error("%m: NSLOTS must be 1 .. 4");
        $finish;
    end
    if (SPH < 1 || SPH > 65535 || NMAX > 15) begin
        $error("%m: SPH must be 1 .. 65535 and NMAX <= 15 (register fields CAPS3.GOLD_SPH, GOLD_NMAX)");
        $finish;
    end
    if (RES_W > 64 || HOP_W > 12 || KW > 5) begin
        $error("%m: HOP_W <= 12 and KW <= 5 (register fields TONE_HOP, TONE_WINDOW)");
        $finish;
    end
end

// ------------------------------------------------------------------ register block
reg dp_rst_reg, gold_rst_reg;
wire       ctrl_tone_en, ctrl_gold_en, ctrl_adc_en, ctrl_src_sel, ctrl_soft_rst;
wire       irq_en_tone, irq_en_gold, irq_en_flags;
wire       irq_status_tone, irq_status_gold, irq_status_flags;
wire       flags_adc_sat, flags_adc_ovf, flags_tone_ovf, flags_gold_ovf, flags_cfg_err;
wire       flags_adc_sat_swmod, flags_adc_ovf_swmod, flags_tone_ovf_swmod, flags_gold_ovf_swmod;
wire       flags_cfg_err_swmod;
wire [31:0] scratch_value;
wire [5:0]  tone_window_hops;
wire [11:0] tone_hop_samples;
wire [15:0] tone_coef_addr_addr;
wire [31:0] tone_coef_data_data;
wire        tone_coef_data_data_swmod, tone_commit_commit;
wire [3:0]  gold_cfg_n, gold_cfg_slot_en, gold_cfg_acq_shift;
wire [15:0] gold_thresh_peak2, gold_thresh_mean;
wire        gold_apply_apply;
wire [15:0] gold_grid_target;
wire [43:0] gold_code_index;
wire [31:0] replay_data_lo_data, replay_data_hi_data;
wire [31:0] tsrc_value_lo_value, tsrc_value_hi_value;
wire        replay_data_hi_data_swmod;
wire [15:0] replay_addr_addr;

wire        tone_res_wr_en, tone_res_wr_commit;
wire [6:0]  tone_res_wr_addr;
wire [31:0] tone_res_wr_data;
reg         gold_res_wr_en_reg, gold_res_wr_commit_reg;
reg  [6:0]  gold_res_wr_addr_reg;
reg  [31:0] gold_res_wr_data_reg;
wire status_tone_valid, status_gold_valid, status_src_active, status_flags_any;
wire status_tone_coef_pending, status_gold_cfg_pending;
wire ev_tone, ev_gold;
wire ev_adc_sat, ev_adc_ovf, ev_tone_ovf, ev_gold_ovf, ev_cfg_err;
wire [TFLAGS_W-1:0] tone_flags;
wire [7:0] gold_stat_flags;

psdrx_ctrl ctrl_inst (
    .clk(clk),
    .rst(rst),
    .s_axil_awaddr(s_axil_awaddr),
    .s_axil_awprot(s_axil_awprot),
    .s_axil_awvalid(s_axil_awvalid),
    .s_axil_awready(s_axil_awready),
    .s_axil_wdata(s_axil_wdata),
    .s_axil_wstrb(s_axil_wstrb),
    .s_axil_wvalid(s_axil_wvalid),
    .s_axil_wready(s_axil_wready),
    .s_axil_bresp(s_axil_bresp),
    .s_axil_bvalid(s_axil_bvalid),
    .s_axil_bready(s_axil_bready),
    .s_axil_araddr(s_axil_araddr),
    .s_axil_arprot(s_axil_arprot),
    .s_axil_arvalid(s_axil_arvalid),
    .s_axil_arready(s_axil_arready),
    .s_axil_rdata(s_axil_rdata),
    .s_axil_rresp(s_axil_rresp),
    .s_axil_rvalid(s_axil_rvalid),
    .s_axil_rready(s_axil_rready),
    .irq(irq),
    .tone_res_wr_en(tone_res_wr_en),
    .tone_res_wr_addr(tone_res_wr_addr),
    .tone_res_wr_data(tone_res_wr_data),
    .tone_res_wr_commit(tone_res_wr_commit),
    .tone_res_clear(dp_rst_reg),
    .gold_res_wr_en(gold_res_wr_en_reg),
    .gold_res_wr_addr(gold_res_wr_addr_reg),
    .gold_res_wr_data(gold_res_wr_data_reg),
    .gold_res_wr_commit(gold_res_wr_commit_reg),
    .gold_res_clear(dp_rst_reg),
    .scratch_value(scratch_value),
    .caps0_nch(8'd4),
    .caps0_nbands(NBANDS[7:0]),
    .caps0_nslots(NSLOTS[7:0]),
    .caps0_adc_bits(8'd12),
    .caps1_sumsq_bits(RES_W[7:0]),
    .caps1_coef_bits(CW[7:0]),
    .caps1_gold_mag_bits(MW[7:0]),
    .caps1_replay_log2(REPLAY_LOG2[7:0]),
    .caps2_noise_band(1'b1),
    .caps2_nsec(NSEC[3:0]),
    .caps2_coefs_per_band(COEFS_PER_BAND),
    .caps2_decim(DECIM[15:0]),
    .caps3_gold_sph(SPH[15:0]),
    .caps3_gold_nmax(NMAX[3:0]),
    .ctrl_tone_en(ctrl_tone_en),
    .ctrl_gold_en(ctrl_gold_en),
    .ctrl_adc_en(ctrl_adc_en),
    .ctrl_src_sel(ctrl_src_sel),
    .ctrl_soft_rst(ctrl_soft_rst),
    .status_tone_valid(status_tone_valid),
    .status_gold_valid(status_gold_valid),
    .status_src_active(status_src_active),
    .status_flags_any(status_flags_any),
    .status_tone_coef_pending(status_tone_coef_pending),
    .status_gold_cfg_pending(status_gold_cfg_pending),
    .irq_en_tone(irq_en_tone),
    .irq_en_gold(irq_en_gold),
    .irq_en_flags(irq_en_flags),
    .irq_status_tone(irq_status_tone),
    .irq_status_tone_hwset(ev_tone),
    .irq_status_gold(irq_status_gold),
    .irq_status_gold_hwset(ev_gold),
    .irq_status_flags(irq_status_flags),
    .irq_status_flags_hwset(ev_adc_sat | ev_adc_ovf | ev_tone_ovf | ev_gold_ovf | ev_cfg_err),
    .flags_adc_sat(flags_adc_sat),
    .flags_adc_sat_hwset(ev_adc_sat),
    .flags_adc_sat_swmod(flags_adc_sat_swmod),
    .flags_adc_ovf(flags_adc_ovf),
    .flags_adc_ovf_hwset(ev_adc_ovf),
    .flags_adc_ovf_swmod(flags_adc_ovf_swmod),
    .flags_tone_ovf(flags_tone_ovf),
    .flags_tone_ovf_hwset(ev_tone_ovf),
    .flags_tone_ovf_swmod(flags_tone_ovf_swmod),
    .flags_gold_ovf(flags_gold_ovf),
    .flags_gold_ovf_hwset(ev_gold_ovf),
    .flags_gold_ovf_swmod(flags_gold_ovf_swmod),
    .flags_cfg_err(flags_cfg_err),
    .flags_cfg_err_hwset(ev_cfg_err),
    .flags_cfg_err_swmod(flags_cfg_err_swmod),
    .tone_flags_value({{(32-TFLAGS_W){1'b0}}, tone_flags}),
    .gold_flags_value(gold_stat_flags),
    .tone_window_hops(tone_window_hops),
    .tone_hop_samples(tone_hop_samples),
    .tone_coef_addr_addr(tone_coef_addr_addr),
    .tone_coef_data_data(tone_coef_data_data),
    .tone_coef_data_data_swmod(tone_coef_data_data_swmod),
    .tone_commit_commit(tone_commit_commit),
    .gold_cfg_n(gold_cfg_n),
    .gold_cfg_slot_en(gold_cfg_slot_en),
    .gold_cfg_acq_shift(gold_cfg_acq_shift),
    .gold_thresh_peak2(gold_thresh_peak2),
    .gold_thresh_mean(gold_thresh_mean),
    .gold_apply_apply(gold_apply_apply),
    .gold_grid_target(gold_grid_target),
    .gold_code_index(gold_code_index),
    .tsrc_ctrl_mode(tsrc_mode),
    .tsrc_rate_cycles(tsrc_rate),
    .tsrc_value_lo_value(tsrc_value_lo_value),
    .tsrc_value_hi_value(tsrc_value_hi_value),
    .replay_len_len(replay_len),
    .replay_addr_addr(replay_addr_addr),
    .replay_data_lo_data(replay_data_lo_data),
    .replay_data_hi_data(replay_data_hi_data),
    .replay_data_hi_data_swmod(replay_data_hi_data_swmod)
);

// the scratch word has no hardware effect
wire unused_scratch = &{1'b0, scratch_value, irq_en_tone, irq_en_gold, irq_en_flags,
                        irq_status_tone, irq_status_gold, irq_status_flags};

assign src_sel = ctrl_src_sel;
assign adc_en = ctrl_adc_en;
assign tsrc_value = {tsrc_value_hi_value, tsrc_value_lo_value};
assign replay_wr_en = replay_data_hi_data_swmod;
assign replay_wr_addr = replay_addr_addr;
assign replay_wr_data = {replay_data_hi_data, replay_data_lo_data};

// ------------------------------------------------------------------ data-path resets
always @(posedge clk) begin
    dp_rst_reg <= rst || ctrl_soft_rst;
    gold_rst_reg <= rst || ctrl_soft_rst || !ctrl_gold_en;
end

// ------------------------------------------------------------------ stream broadcast
wire tone_tready, gold_tready;
wire tone_rdy_eff = tone_tready;
wire gold_rdy_eff = gold_tready || !ctrl_gold_en;
assign s_axis_tready = tone_rdy_eff && gold_rdy_eff;
wire tone_tvalid = s_axis_tvalid && gold_rdy_eff;
wire gold_tvalid = s_axis_tvalid && tone_rdy_eff && ctrl_gold_en;

// source activity: a beat within the last 1024 cycles
reg [10:0] idle_cnt_reg;
always @(posedge clk) begin
    if (rst) begin
        idle_cnt_reg <= 11'd1024;
    end else if (s_axis_tvalid && s_axis_tready) begin
        idle_cnt_reg <= 11'd0;
    end else if (!idle_cnt_reg[10]) begin
        idle_cnt_reg <= idle_cnt_reg + 11'd1;
    end
end
assign status_src_active = !idle_cnt_reg[10];

// ------------------------------------------------------------------ tone path
// coefficient writes: address inside the set and value a CW-bit two's-complement word,
// zero-extended (as psdrx.hw.tone.coef_writes gives it) or sign-extended to 32 bits
wire coef_addr_ok = tone_coef_addr_addr < NCOEF;
wire coef_val_ok = (tone_coef_data_data[31:CW] == {(32-CW){1'b0}}) ||
                   (tone_coef_data_data[31:CW-1] == {(33-CW){1'b1}});
wire coef_we = tone_coef_data_data_swmod && coef_addr_ok && coef_val_ok;
reg  coef_bad_reg;
always @(posedge clk) begin
    coef_bad_reg <= !rst && tone_coef_data_data_swmod && !(coef_addr_ok && coef_val_ok);
end

wire [RES_W-1:0]   tone_rd_data;
wire [CHW+BW-1:0]  tone_rd_addr;
wire [31:0]        tone_seq;
wire               tone_valid, tone_lock;
wire               tone_coef_pending;
wire               tone_mon_valid, tone_mon_last;
wire [BW-1:0]      tone_mon_band;
wire [NCH*DW-1:0]  tone_mon_data;
wire               tone_flags_clear;

psdrx_tone_path #(
    .NCH(NCH),
    .NBANDS(NBANDS),
    .NSEC(NSEC),
    .DECIM(DECIM),
    .CIC_ORDER(CIC_ORDER),
    .HOP_W(HOP_W),
    .KW(KW),
    .CW(TONE_CW),
    .CFRAC(TONE_CFRAC)
)
tone_inst (
    .clk(clk),
    .rst(dp_rst_reg),
    .s_axis_tdata(s_axis_tdata),
    .s_axis_tvalid(tone_tvalid),
    .s_axis_tready(tone_tready),
    .cfg_enable(ctrl_tone_en),
    .cfg_hop(tone_hop_samples[HOP_W-1:0]),
    .cfg_win_hops(tone_window_hops[KW:0]),
    .cfg_coef_we(coef_we),
    .cfg_coef_addr(tone_coef_addr_addr[CA_W-1:0]),
    .cfg_coef_data(tone_coef_data_data[CW-1:0]),
    .cfg_commit(tone_commit_commit),
    .coef_pending(tone_coef_pending),
    .res_lock(tone_lock),
    .res_rd_addr(tone_rd_addr),
    .res_rd_data(tone_rd_data),
    .res_seq(tone_seq),
    .res_valid(tone_valid),
    .mon_valid(tone_mon_valid),
    .mon_band(tone_mon_band),
    .mon_last(tone_mon_last),
    .mon_data(tone_mon_data),
    .flags(tone_flags),
    .flags_clear(tone_flags_clear)
);

wire unused_tone_mon = &{1'b0, tone_mon_valid, tone_mon_band, tone_mon_last, tone_mon_data,
                         tone_coef_addr_addr, tone_hop_samples, tone_window_hops};
assign status_tone_coef_pending = tone_coef_pending;

// TONE_RES: word 0 SEQ, word 0x40 + 2e (+1) = SUMSQ[e] LO (HI), e = band*NCH + ch
psdrx_tone_mirror #(
    .NCH(NCH),
    .NBT(NBT),
    .BW(BW),
    .CHW(CHW),
    .RES_W(RES_W),
    .RD_LAT(2),
    .WA_W(7),
    .WBASE(64)
)
tone_mirror_inst (
    .clk(clk),
    .rst(dp_rst_reg),
    .res_lock(tone_lock),
    .res_rd_addr(tone_rd_addr),
    .res_rd_data(tone_rd_data),
    .res_seq(tone_seq),
    .res_valid(tone_valid),
    .wr_en(tone_res_wr_en),
    .wr_addr(tone_res_wr_addr),
    .wr_data(tone_res_wr_data),
    .wr_commit(tone_res_wr_commit)
);
assign ev_tone = tone_res_wr_commit;

// ------------------------------------------------------------------ Gold path
wire                      gold_res_valid, gold_res_last;
wire [7:0]                gold_res_idx;
wire [31:0]               gold_res_data;
wire                      gold_cfg_pending;
wire                      gold_stat_clear;

psdrx_gold_path #(
    .NCH(NCH),
    .NSLOTS(NSLOTS),
    .NMAX(NMAX),
    .SPH(SPH),
    .DC_LOG2(DC_LOG2),
    .FE_SHIFT(FE_SHIFT)
)
gold_inst (
    .clk(clk),
    .rst(gold_rst_reg),
    .s_axis_tdata(s_axis_tdata),
    .s_axis_tvalid(gold_tvalid),
    .s_axis_tready(gold_tready),
    .cfg_n(gold_cfg_n),
    .cfg_code_index(gold_code_index[11*NSLOTS-1:0]),
    .cfg_slot_enable(gold_cfg_slot_en[NSLOTS-1:0]),
    .cfg_acq_shift(gold_cfg_acq_shift),
    .cfg_detect_thresholds({gold_thresh_mean, gold_thresh_peak2}),
    .cfg_apply(gold_apply_apply),
    .cfg_pending(gold_cfg_pending),
    .cfg_grid_target(gold_grid_target),
    .m_res_valid(gold_res_valid),
    .m_res_idx(gold_res_idx),
    .m_res_data(gold_res_data),
    .m_res_last(gold_res_last),
    .stat_clear(gold_stat_clear),
    .stat_flags(gold_stat_flags)
);

wire unused_gold_cfg = &{1'b0, gold_code_index, gold_cfg_slot_en};
assign status_gold_cfg_pending = gold_cfg_pending;

// GOLD_RES writer: the Gold path streams every result word of a period into the snapshot
// RAM's back bank as soon as it is computed (its word layout is GOLD_RES: INFO, the slot
// words at 0x40 + 16 s + j, then SEQ, word 0, the number of periods published, which
// commits the set)
reg             gold_have_reg, tone_have_reg;

always @(posedge clk) begin
    if (dp_rst_reg) begin
        gold_res_wr_en_reg <= 1'b0;
        gold_res_wr_commit_reg <= 1'b0;
        gold_have_reg <= 1'b0;
        tone_have_reg <= 1'b0;
    end else begin
        gold_res_wr_en_reg <= gold_res_valid;
        gold_res_wr_commit_reg <= gold_res_valid && gold_res_last;
        gold_res_wr_addr_reg <= gold_res_idx[6:0];
        gold_res_wr_data_reg <= gold_res_data;
        gold_have_reg <= gold_have_reg || gold_res_wr_commit_reg;
        tone_have_reg <= tone_have_reg || tone_res_wr_commit;
    end
end
wire unused_gold_idx = gold_res_idx[7];
assign status_tone_valid = tone_have_reg;
assign status_gold_valid = gold_have_reg;
assign ev_gold = gold_res_wr_commit_reg;

// ------------------------------------------------------------------ sticky flags
// block conditions (levels) -> rising edges set FLAGS bits; clearing a FLAGS bit also
// clears the block's own sticky flags
wire lvl_adc_sat = adc_sat || (|tone_flags[NCH-1:0]);
wire lvl_tone_ovf = |tone_flags[3*NCH-1:NCH];
wire lvl_gold_ovf = |gold_stat_flags[3:0];
wire lvl_cfg_err = tone_flags[3*NCH] || tone_flags[3*NCH+1] || gold_stat_flags[4] || coef_bad_reg ||
                   replay_addr_err;
reg [4:0] lvl_prev_reg;
wire [4:0] lvl_now = {lvl_cfg_err, lvl_gold_ovf, lvl_tone_ovf, adc_ovf, lvl_adc_sat};
wire [4:0] lvl_rise = lvl_now & ~lvl_prev_reg;
always @(posedge clk) begin
    if (rst) begin
        lvl_prev_reg <= 5'd0;
    end else begin
        lvl_prev_reg <= lvl_now;
    end
end
assign ev_adc_sat = lvl_rise[0];
assign ev_adc_ovf = lvl_rise[1];
assign ev_tone_ovf = lvl_rise[2];
assign ev_gold_ovf = lvl_rise[3];
assign ev_cfg_err = lvl_rise[4];
assign status_flags_any = flags_adc_sat | flags_adc_ovf | flags_tone_ovf | flags_gold_ovf |
                          flags_cfg_err;

assign tone_flags_clear = (flags_adc_sat_swmod && !flags_adc_sat) ||
                          (flags_tone_ovf_swmod && !flags_tone_ovf) ||
                          (flags_cfg_err_swmod && !flags_cfg_err);
assign adc_flags_clear = (flags_adc_sat_swmod && !flags_adc_sat) ||
                         (flags_adc_ovf_swmod && !flags_adc_ovf);
assign gold_stat_clear = (flags_gold_ovf_swmod && !flags_gold_ovf) ||
                         (flags_cfg_err_swmod && !flags_cfg_err);

endmodule

`resetall
