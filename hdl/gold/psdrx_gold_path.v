// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_path: the Gold-code path of psdrx (docs/gold_path.md).
 *
 * ADC stream -> shared front end (DC removal, LO mix, half-chip I/Q) -> full-carrier
 * windows w[g] = h[g-1] + h[g] -> per slot all-lag acquisition on the sum of the channels,
 * peak / second peak / mean, electrode I/Q at the peak lag -> magnitudes, ratios, detect ->
 * result snapshot with sequence counter and res_valid pulse, once per code period.
 * Model: sim/psdrx/hw/gold.py run().
 */
module psdrx_gold_path #
(
    // number of ADC channels
    parameter NCH = 4,
    // number of code slots
    parameter NSLOTS = 4,
    // largest supported code degree (5, 6, 9 or 10): memory depth
    parameter NMAX = 10,
    // ADC samples per half chip (100 at 10 MS/s and 50 kHz chips)
    parameter SPH = 100,
    // DC estimate block length 2^DC_LOG2 samples
    parameter DC_LOG2 = 14,
    // right shift of the half-chip integrator
    parameter FE_SHIFT = 9
)
(
    input  wire                       clk,
    input  wire                       rst,

    /*
     * ADC sample stream
     */
    input  wire [16*NCH-1:0]          s_axis_tdata,
    input  wire                       s_axis_tvalid,
    output wire                       s_axis_tready,

    /*
     * Configuration (sampled on cfg_apply and once after reset, committed at the next
     * period boundary once the codes are prepared)
     */
    input  wire [3:0]                 cfg_n,
    input  wire [11*NSLOTS-1:0]       cfg_code_index,
    input  wire [NSLOTS-1:0]          cfg_slot_enable,
    input  wire [3:0]                 cfg_acq_shift,
    input  wire [31:0]                cfg_detect_thresholds,   // {pm u12.4, ps u12.4}
    input  wire                       cfg_apply,
    output wire                       cfg_pending,

    /*
     * Results (stable between res_valid pulses)
     */
    output wire                       res_valid,
    output wire [31:0]                res_seq,
    output wire [3:0]                 res_n,
    output wire [7:0]                 res_flags,
    output wire [27*NCH*NSLOTS-1:0]   res_mag,
    output wire [11*NSLOTS-1:0]       res_lag,
    output wire [16*NSLOTS-1:0]       res_ratio_ps,
    output wire [16*NSLOTS-1:0]       res_ratio_pm,
    output wire [NSLOTS-1:0]          res_detect,
    output wire [NSLOTS-1:0]          res_enable,
    output wire [11*NSLOTS-1:0]       res_code,

    /*
     * Status
     */
    input  wire                       stat_clear,
    output wire [7:0]                 stat_flags
);

localparam HW = 16;
localparam WW = 17;
localparam EW = 27;
localparam MW = 27;
localparam QW = NMAX - 1;
localparam BW = 2 * HW * NCH;          // period buffer entry: one half-chip word h
localparam SW = HW + 3;                 // channel sum of h (NCH <= 8)
localparam SUMW = 37 + NMAX;
localparam SLW = $clog2(NSLOTS*NCH + 1);

initial begin
    if (NCH < 1 || NCH > 8) begin
        $error("psdrx_gold_path: NCH must be in [1, 8]");
        $finish;
    end
    if (NSLOTS < 1 || NSLOTS > 8) begin
        $error("psdrx_gold_path: NSLOTS must be in [1, 8]");
        $finish;
    end
    if (NMAX != 5 && NMAX != 6 && NMAX != 9 && NMAX != 10) begin
        $error("psdrx_gold_path: NMAX must be 5, 6, 9 or 10");
        $finish;
    end
end

/*
 * Front end
 */
wire [2*HW*NCH-1:0] fe_data;
wire [2*(HW+3)-1:0] fe_sum;
wire [1:0] fe_flags;
wire fe_valid;
wire fe_ready;

psdrx_gold_frontend #(
    .NCH(NCH), .SPH(SPH), .DC_LOG2(DC_LOG2), .FE_SHIFT(FE_SHIFT), .HW(HW)
) frontend_inst (
    .clk(clk), .rst(rst),
    .s_axis_tdata(s_axis_tdata), .s_axis_tvalid(s_axis_tvalid), .s_axis_tready(s_axis_tready),
    .m_h_data(fe_data), .m_h_sum(fe_sum), .m_h_flags(fe_flags), .m_h_valid(fe_valid),
    .m_h_ready(fe_ready)
);

/*
 * Configuration: validate, pend, commit at a boundary
 */
function cfg_n_ok(input [3:0] n);
    begin
        cfg_n_ok = (n == 4'd5 || n == 4'd6 || n == 4'd9 || n == 4'd10) && ({28'd0, n} <= NMAX);
    end
endfunction

reg boot_reg;
reg have_cfg_reg;
reg pend_valid_reg;
reg [3:0] pend_n_reg, cur_n_reg;
reg [3:0] pend_shift_reg, cur_shift_reg;
reg [31:0] pend_thr_reg, cur_thr_reg;
reg [NSLOTS-1:0] pend_en_reg, cur_en_reg;
reg cfg_err_reg;
reg slot_load_reg;

wire [10:0] cfg_len = (11'd1 << cfg_n) - 11'd1;
reg cfg_idx_ok;
integer s;
always @* begin
    cfg_idx_ok = 1'b1;
    for (s = 0; s < NSLOTS; s = s + 1) begin
        if (cfg_code_index[11*s +: 11] > cfg_len + 11'd1) cfg_idx_ok = 1'b0;
    end
end
wire cfg_req = cfg_apply || boot_reg;
wire cfg_good = cfg_n_ok(cfg_n) && cfg_idx_ok;

wire [NSLOTS-1:0] slot_ready;
wire all_ready = &slot_ready;
assign cfg_pending = pend_valid_reg;

/*
 * Engine: one update of every slot per half chip
 */
localparam [1:0] E_IDLE = 2'd0, E_PREP = 2'd1, E_LANE = 2'd2;
reg [1:0] e_state_reg;
reg [NMAX:0] hc_reg;               // half chip within the period, 0 .. 2N-1
reg [2*HW*NCH-1:0] h_cur_reg;
reg [2*SW-1:0] hs_cur_reg, hs_prev_reg;    // {Q, I} channel sums of h[g], h[g-1]
reg [1:0] h_flags_reg;
reg hm1_tog_reg, hm1_ok_reg;
reg [7:0] y_i_reg, y_q_reg;
reg [QW-1:0] q_reg;
reg commit_reg;
reg [3:0] sticky_reg;
reg ph_reg, fresh_reg, bnd_reg, scan_reg, fin_reg;
reg [NMAX-1:0] m_reg;

wire [NMAX:0] cur_len = ({{NMAX{1'b0}}, 1'b1} << cur_n_reg) - 1'b1;
wire [QW-1:0] cur_lastq = ({{(QW-1){1'b0}}, 1'b1} << (cur_n_reg - 4'd1)) - 1'b1;
wire at_bnd = (hc_reg == 0);
wire commit_now = at_bnd && pend_valid_reg && all_ready && !cfg_req && !slot_load_reg;
wire may_go = !(at_bnd && !have_cfg_reg && !commit_now);
assign fe_ready = (e_state_reg == E_IDLE) && may_go;

// acquisition input: sum over the channels of the windows w[g] = h[g-1] + h[g]
wire signed [WW+3:0] ysum_i = $signed({{(WW+4-SW){hs_cur_reg[SW-1]}}, hs_cur_reg[0 +: SW]}) +
                              $signed({{(WW+4-SW){hs_prev_reg[SW-1]}}, hs_prev_reg[0 +: SW]});
wire signed [WW+3:0] ysum_q = $signed({{(WW+4-SW){hs_cur_reg[2*SW-1]}}, hs_cur_reg[SW +: SW]}) +
                              $signed({{(WW+4-SW){hs_prev_reg[2*SW-1]}}, hs_prev_reg[SW +: SW]});
wire signed [WW+3:0] ysh_i = ysum_i >>> cur_shift_reg;
wire signed [WW+3:0] ysh_q = ysum_q >>> cur_shift_reg;
wire ysat_i = (ysh_i > 127) || (ysh_i < -128);
wire ysat_q = (ysh_q > 127) || (ysh_q < -128);
wire [7:0] y_i_next = (ysh_i > 127) ? 8'h7f : (ysh_i < -128) ? 8'h80 : ysh_i[7:0];
wire [7:0] y_q_next = (ysh_q > 127) ? 8'h7f : (ysh_q < -128) ? 8'h80 : ysh_q[7:0];

// period buffer: the half-chip words h of the current period, entry {m, phi} for
// half chip 2m + phi; {all ones, t} (m = 2^NMAX - 1 is never a chip) alternately hold
// the last word of the previous period, h[-1], which the electrode pass needs too
reg [BW-1:0] buf_w [0:(2<<NMAX)-1];
reg [NMAX-1:0] el_addr_reg;
reg [BW-1:0] el_w_reg;
reg el_par_reg, el_pre_reg, el_first_reg, el_fzero_reg, el_last_reg, el_gpar_reg;
reg el_hm1_sel_reg, el_hm1_ok_reg;

// one write port: h[g] at the lane's first cycle; in the period's last half chip also
// h[-1] of the next period (the same word) at the second cycle
wire buf_we = (e_state_reg == E_LANE) && (q_reg == 0 || (q_reg == 1 && scan_reg));
wire [NMAX:0] buf_wa = (q_reg == 0) ? {m_reg, ph_reg} : {{NMAX{1'b1}}, hm1_tog_reg};
wire [NMAX:0] buf_ra = el_pre_reg ? {{NMAX{1'b1}}, el_hm1_sel_reg} : {el_addr_reg, el_par_reg};
always @(posedge clk) begin
    if (buf_we) begin
        buf_w[buf_wa] <= h_cur_reg;
    end
end
wire [BW-1:0] el_w = el_w_reg;

wire lane_valid = (e_state_reg == E_LANE);
wire lane_first = lane_valid && (q_reg == 0);
wire lane_last = lane_valid && (q_reg == cur_lastq);

// post-processing state (declared here for the overrun check)
localparam [2:0] P_IDLE = 3'd0, P_PEAK = 3'd1, P_EL = 3'd2, P_SQ = 3'd3, P_DIV = 3'd4,
                 P_PUB = 3'd5;
reg [2:0] p_state_reg;
reg el_run_reg;

always @(posedge clk) begin
    boot_reg <= 1'b0;
    slot_load_reg <= 1'b0;
    commit_reg <= 1'b0;

    // configuration
    if (cfg_req) begin
        if (cfg_good) begin
            pend_valid_reg <= 1'b1;
            pend_n_reg <= cfg_n;
            pend_shift_reg <= cfg_acq_shift;
            pend_thr_reg <= cfg_detect_thresholds;
            pend_en_reg <= cfg_slot_enable;
            slot_load_reg <= 1'b1;
        end else begin
            cfg_err_reg <= 1'b1;
        end
    end

    case (e_state_reg)
        E_IDLE: begin
            if (fe_valid && fe_ready) begin
                h_cur_reg <= fe_data;
                hs_cur_reg <= fe_sum;
                h_flags_reg <= fe_flags;
                if (commit_now) begin
                    commit_reg <= 1'b1;
                    have_cfg_reg <= 1'b1;
                    pend_valid_reg <= 1'b0;
                    cur_n_reg <= pend_n_reg;
                    cur_shift_reg <= pend_shift_reg;
                    cur_thr_reg <= pend_thr_reg;
                    cur_en_reg <= pend_en_reg;
                end
                e_state_reg <= E_PREP;
            end
        end
        E_PREP: begin
            hs_prev_reg <= hs_cur_reg;
            y_i_reg <= y_i_next;
            y_q_reg <= y_q_next;
            sticky_reg <= sticky_reg | {1'b0, ysat_i | ysat_q, h_flags_reg};
            ph_reg <= hc_reg[0];
            m_reg <= hc_reg[NMAX:1];
            fresh_reg <= (hc_reg[NMAX:1] == 0);
            bnd_reg <= (hc_reg == 0);
            scan_reg <= (hc_reg == {cur_len[NMAX-1:0], 1'b0} - 1'b1);
            fin_reg <= (hc_reg[NMAX:1] == cur_len[NMAX-1:0] - 1'b1);
            q_reg <= 0;
            e_state_reg <= E_LANE;
        end
        default: begin
            if (q_reg == 1 && scan_reg) begin
                hm1_tog_reg <= !hm1_tog_reg;
                hm1_ok_reg <= 1'b1;
            end
            if (q_reg == 0) begin
                // the electrode pass of the previous period must have read this entry
                if ((p_state_reg == P_PEAK) || (el_run_reg && m_reg >= el_addr_reg)) begin
                    sticky_reg[3] <= 1'b1;
                end
            end
            q_reg <= q_reg + 1'b1;
            if (q_reg == cur_lastq) begin
                e_state_reg <= E_IDLE;
                hc_reg <= scan_reg ? {(NMAX+1){1'b0}} : hc_reg + 1'b1;
            end
        end
    endcase

    if (stat_clear) begin
        sticky_reg <= 0;
        cfg_err_reg <= 1'b0;
    end

    if (rst) begin
        boot_reg <= 1'b1;
        have_cfg_reg <= 1'b0;
        pend_valid_reg <= 1'b0;
        cfg_err_reg <= 1'b0;
        e_state_reg <= E_IDLE;
        hc_reg <= 0;
        hs_prev_reg <= 0;
        hm1_tog_reg <= 1'b0;
        hm1_ok_reg <= 1'b0;
        sticky_reg <= 0;
        commit_reg <= 1'b0;
        slot_load_reg <= 1'b0;
    end
end

assign stat_flags = {3'b000, cfg_err_reg, sticky_reg};

/*
 * Slots
 */
wire [NSLOTS-1:0] pk_done;
wire [(NMAX+1)*NSLOTS-1:0] pk_lag;
wire [36*NSLOTS-1:0] pk_peak, pk_second;
wire [SUMW*NSLOTS-1:0] pk_sum;
wire [2*EW*NCH*NSLOTS-1:0] el_acc;
wire [11*NSLOTS-1:0] cur_index;
reg el_start_reg, el_valid_reg;

reg [11*NSLOTS-1:0] cfg_idx_hold_reg;
reg [3:0] cfg_n_hold_reg;
always @(posedge clk) begin
    if (cfg_req && cfg_good) begin
        cfg_idx_hold_reg <= cfg_code_index;
        cfg_n_hold_reg <= cfg_n;
    end
end

// LFSR masks {ones, top, p2 taps, p1 taps} (state s[j] = a[k+j], taps of psdrx.gold)
function [NMAX-1:0] mask_of(input [3:0] n, input p2);
    reg [9:0] mm;
    begin
        case (n)
            4'd5:    mm = p2 ? 10'b00000_11101 : 10'b00000_00101;
            4'd6:    mm = p2 ? 10'b0000_100111 : 10'b0000_000011;
            4'd9:    mm = p2 ? 10'b0_001011001 : 10'b0_000010001;
            default: mm = p2 ? 10'b1101001101  : 10'b0000001001;
        endcase
        mask_of = mm[NMAX-1:0];
    end
endfunction

function [4*NMAX-1:0] masks_of(input [3:0] n);
    integer i;
    reg [NMAX-1:0] ones, top;
    begin
        for (i = 0; i < NMAX; i = i + 1) begin
            ones[i] = (i < n);
            top[i] = (i[3:0] == n - 4'd1);
        end
        masks_of = {ones, top, mask_of(n, 1'b1), mask_of(n, 1'b0)};
    end
endfunction

// shared by all slots: pending (sampled configuration), current (committed at the
// boundary), scanned (the period whose electrode pass runs after the boundary)
reg [4*NMAX-1:0] msk_pend_reg, msk_cur_reg, msk_scan_reg;
always @(posedge clk) begin
    if (slot_load_reg) begin
        msk_pend_reg <= masks_of(cfg_n_hold_reg);
    end
    if (commit_reg) begin
        msk_cur_reg <= msk_pend_reg;
    end
    if (e_state_reg == E_LANE && fin_reg && !ph_reg && q_reg == 0) begin
        msk_scan_reg <= msk_cur_reg;
    end
end

genvar g;
generate
    for (g = 0; g < NSLOTS; g = g + 1) begin : g_slot
        psdrx_gold_slot #(.NMAX(NMAX), .NCH(NCH), .WW(HW), .EW(EW)) slot_inst (
            .clk(clk), .rst(rst),
            .cfg_load(slot_load_reg),
            .cfg_n(cfg_n_hold_reg),
            .cfg_index(cfg_idx_hold_reg[11*g +: 11]),
            .pend_ready(slot_ready[g]),
            .commit(commit_reg),
            .cur_index(cur_index[11*g +: 11]),
            .msk_pend(msk_pend_reg),
            .msk_cur(msk_cur_reg),
            .msk_scan(msk_scan_reg),
            .lane_valid(lane_valid),
            .lane_q(q_reg),
            .lane_first_word(lane_first),
            .lane_last_word(lane_last),
            .lane_phase(ph_reg),
            .lane_fresh(fresh_reg),
            .lane_boundary(bnd_reg),
            .lane_scan(fin_reg),
            .lane_y_i(y_i_reg),
            .lane_y_q(y_q_reg),
            .pk_done(pk_done[g]),
            .pk_lag(pk_lag[(NMAX+1)*g +: NMAX+1]),
            .pk_peak(pk_peak[36*g +: 36]),
            .pk_second(pk_second[36*g +: 36]),
            .pk_sum(pk_sum[SUMW*g +: SUMW]),
            .el_start(el_start_reg),
            .el_valid(el_valid_reg),
            .el_par(el_gpar_reg),
            .el_first(el_first_reg),
            .el_first_zero(el_fzero_reg),
            .el_last(el_last_reg),
            .el_w(el_w),
            .el_acc(el_acc[2*EW*NCH*g +: 2*EW*NCH])
        );
    end
endgenerate

/*
 * Post-processing: electrode pass, magnitudes, ratios, publish
 */
reg [3:0] snap_n_reg;
reg [31:0] snap_thr_reg;
reg [NSLOTS-1:0] snap_en_reg;
reg [11*NSLOTS-1:0] snap_code_reg;
reg [7:0] snap_flags_reg;
reg [NMAX:0] snap_len_reg;

reg [SLW-1:0] pj_reg;          // slot*NCH + channel (P_SQ) or 2*slot + which (P_DIV)
reg [1:0] sub_reg;
reg [27*NCH*NSLOTS-1:0] mag_reg;
reg [16*NSLOTS-1:0] rps_reg, rpm_reg;

reg sq_start_reg;
// serial squares: x = |E_I|^2 + |E_Q|^2 by MSB-first shift-add, one bit of both per cycle
reg [EW-1:0] sq_ai_reg, sq_aq_reg;
reg [2*EW-1:0] sq_x_reg;
reg [4:0] sq_k_reg;
localparam [4:0] SQ_K0 = EW - 1;
wire sq_done;
wire [MW-1:0] sq_root;

reg div_start_reg;
reg [51:0] div_num_reg;
reg [SUMW-1:0] div_den_reg;
wire div_done;
wire [15:0] div_q;

psdrx_gold_isqrt #(.W(2*EW)) isqrt_inst (
    .clk(clk), .rst(rst), .start(sq_start_reg), .x(sq_x_reg), .done(sq_done), .root(sq_root)
);

psdrx_gold_div #(.NW(52), .DW(SUMW), .QW(16)) div_inst (
    .clk(clk), .rst(rst), .start(div_start_reg), .num(div_num_reg), .den(div_den_reg),
    .done(div_done), .quot(div_q)
);

// selected electrode accumulator (I, Q) and slot peak values (AND-OR multiplexers)
wire [SLW-1:0] sel_slot_div = pj_reg >> 1;
reg [EW-1:0] sel_ei, sel_eq;
reg [35:0] sel_m1, sel_s;
reg [SUMW-1:0] sel_sum;
integer u;
always @* begin
    sel_ei = 0;
    sel_eq = 0;
    for (u = 0; u < NSLOTS*NCH; u = u + 1) begin
        sel_ei = sel_ei | (el_acc[2*EW*u +: EW] & {EW{pj_reg == u[SLW-1:0]}});
        sel_eq = sel_eq | (el_acc[2*EW*u+EW +: EW] & {EW{pj_reg == u[SLW-1:0]}});
    end
    sel_m1 = 0;
    sel_s = 0;
    sel_sum = 0;
    for (u = 0; u < NSLOTS; u = u + 1) begin
        sel_m1 = sel_m1 | (pk_peak[36*u +: 36] & {36{sel_slot_div == u[SLW-1:0]}});
        sel_s = sel_s | (pk_second[36*u +: 36] & {36{sel_slot_div == u[SLW-1:0]}});
        sel_sum = sel_sum | (pk_sum[SUMW*u +: SUMW] & {SUMW{sel_slot_div == u[SLW-1:0]}});
    end
end
wire [51:0] m1_x = {16'd0, sel_m1};
// 2N * M1 = (M1 << (n + 1)) - (M1 << 1) for the four supported n
reg [51:0] m1_sh;
always @* begin
    case (snap_n_reg)
        4'd5:    m1_sh = m1_x << 6;
        4'd6:    m1_sh = m1_x << 7;
        4'd9:    m1_sh = m1_x << 10;
        default: m1_sh = m1_x << 11;
    endcase
end
wire [51:0] m1_2n = m1_sh - (m1_x << 1);
// |E| (E >= -2^(EW-1) + 1: E is a sum of N < 2^NMAX words of WW bits, EW >= WW + NMAX)
wire [EW-1:0] abs_ei = sel_ei[EW-1] ? (~sel_ei + 1'b1) : sel_ei;
wire [EW-1:0] abs_eq = sel_eq[EW-1] ? (~sel_eq + 1'b1) : sel_eq;
wire [EW:0] sq_bits = {1'b0, sq_ai_reg & {EW{sq_ai_reg[sq_k_reg]}}} +
                      {1'b0, sq_aq_reg & {EW{sq_aq_reg[sq_k_reg]}}};

reg res_valid_reg;
reg [31:0] res_seq_reg, seq_cnt_reg;
reg [3:0] res_n_reg;
reg [7:0] res_flags_reg;
reg [27*NCH*NSLOTS-1:0] res_mag_reg;
reg [11*NSLOTS-1:0] res_lag_reg, res_code_reg;
reg [16*NSLOTS-1:0] res_ps_reg, res_pm_reg;
reg [NSLOTS-1:0] res_det_reg, res_en_reg;

wire [11*NSLOTS-1:0] lag_ext;
generate
    for (g = 0; g < NSLOTS; g = g + 1) begin : g_lag
        if (NMAX >= 10) begin : g_full
            assign lag_ext[11*g +: 11] = pk_lag[(NMAX+1)*g +: 11];
        end else begin : g_ext
            assign lag_ext[11*g +: 11] = {{(10-NMAX){1'b0}}, pk_lag[(NMAX+1)*g +: NMAX+1]};
        end
    end
endgenerate

integer t;
always @(posedge clk) begin
    el_start_reg <= 1'b0;
    el_valid_reg <= 1'b0;
    sq_start_reg <= 1'b0;
    div_start_reg <= 1'b0;
    res_valid_reg <= 1'b0;

    // the period snapshot is taken when the scan update starts
    if (e_state_reg == E_LANE && scan_reg && q_reg == 0) begin
        snap_n_reg <= cur_n_reg;
        snap_len_reg <= cur_len;
        snap_thr_reg <= cur_thr_reg;
        snap_en_reg <= cur_en_reg;
        snap_code_reg <= cur_index;
        snap_flags_reg <= {3'b000, cfg_err_reg, sticky_reg};
        // h[-1] of this period was written with the other toggle value (0 after reset)
        el_hm1_sel_reg <= !hm1_tog_reg;
        el_hm1_ok_reg <= hm1_ok_reg;
        p_state_reg <= P_PEAK;
    end

    case (p_state_reg)
        P_PEAK: begin
            if (&pk_done) begin
                el_start_reg <= 1'b1;
                el_addr_reg <= 0;
                el_par_reg <= 1'b0;
                el_pre_reg <= 1'b1;
                el_run_reg <= 1'b1;
                p_state_reg <= P_EL;
            end
        end
        P_EL: begin
            // present h[-1], then h[g] for g = 2m + phi = 0 .. 2N-1
            if (el_run_reg) begin
                el_valid_reg <= 1'b1;
                el_first_reg <= el_pre_reg;
                el_fzero_reg <= el_pre_reg && !el_hm1_ok_reg;
                el_gpar_reg <= el_pre_reg || el_par_reg;
                el_last_reg <= !el_pre_reg && el_par_reg &&
                               ({1'b0, el_addr_reg} == snap_len_reg - 1'b1);
                el_w_reg <= buf_w[buf_ra];
                if (el_pre_reg) begin
                    el_pre_reg <= 1'b0;
                end else begin
                    el_par_reg <= !el_par_reg;
                    if (el_par_reg) begin
                        el_addr_reg <= el_addr_reg + 1'b1;
                        if ({1'b0, el_addr_reg} == snap_len_reg - 1'b1) begin
                            el_run_reg <= 1'b0;
                        end
                    end
                end
            end else if (!el_valid_reg) begin
                pj_reg <= 0;
                sub_reg <= 0;
                p_state_reg <= P_SQ;
            end
        end
        P_SQ: begin
            case (sub_reg)
                2'd0: begin
                    sq_ai_reg <= abs_ei;
                    sq_aq_reg <= abs_eq;
                    sq_x_reg <= 0;
                    sq_k_reg <= SQ_K0;
                    sub_reg <= 2'd1;
                end
                2'd1: begin
                    // x = 2 x + a_I[k] a_I + a_Q[k] a_Q, k = EW-1 .. 0
                    sq_x_reg <= {sq_x_reg[2*EW-2:0], 1'b0} + {{(EW-1){1'b0}}, sq_bits};
                    sq_k_reg <= sq_k_reg - 1'b1;
                    if (sq_k_reg == 0) begin
                        sq_start_reg <= 1'b1;
                        sub_reg <= 2'd2;
                    end
                end
                default: begin
                    if (sq_done) begin
                        for (t = 0; t < NSLOTS*NCH; t = t + 1) begin
                            if (pj_reg == t[SLW-1:0]) mag_reg[MW*t +: MW] <= sq_root;
                        end
                        sub_reg <= 2'd0;
                        if (pj_reg == NSLOTS*NCH-1) begin
                            pj_reg <= 0;
                            p_state_reg <= P_DIV;
                        end else begin
                            pj_reg <= pj_reg + 1'b1;
                        end
                    end
                end
            endcase
        end
        P_DIV: begin
            case (sub_reg)
                2'd0: begin
                    if (pj_reg[0]) begin
                        div_num_reg <= m1_2n << 4;
                        div_den_reg <= sel_sum;
                    end else begin
                        div_num_reg <= m1_x << 4;
                        div_den_reg <= {{(SUMW-36){1'b0}}, sel_s};
                    end
                    div_start_reg <= 1'b1;
                    sub_reg <= 2'd1;
                end
                default: begin
                    if (div_done) begin
                        for (t = 0; t < NSLOTS; t = t + 1) begin
                            if (sel_slot_div == t[SLW-1:0] && pj_reg[0]) begin
                                rpm_reg[16*t +: 16] <= (sel_m1 == 0) ? 16'd0 : div_q;
                            end
                            if (sel_slot_div == t[SLW-1:0] && !pj_reg[0]) begin
                                rps_reg[16*t +: 16] <= (sel_m1 == 0) ? 16'd0 : div_q;
                            end
                        end
                        sub_reg <= 2'd0;
                        if (pj_reg == 2*NSLOTS-1) begin
                            p_state_reg <= P_PUB;
                        end else begin
                            pj_reg <= pj_reg + 1'b1;
                        end
                    end
                end
            endcase
        end
        P_PUB: begin
            res_valid_reg <= 1'b1;
            res_seq_reg <= seq_cnt_reg;
            seq_cnt_reg <= seq_cnt_reg + 1'b1;
            res_n_reg <= snap_n_reg;
            res_flags_reg <= snap_flags_reg;
            res_mag_reg <= mag_reg;
            res_code_reg <= snap_code_reg;
            res_en_reg <= snap_en_reg;
            res_ps_reg <= rps_reg;
            res_pm_reg <= rpm_reg;
            for (t = 0; t < NSLOTS; t = t + 1) begin
                res_lag_reg[11*t +: 11] <= lag_ext[11*t +: 11];
                res_det_reg[t] <= snap_en_reg[t] &&
                    (rps_reg[16*t +: 16] >= snap_thr_reg[15:0]) &&
                    (rpm_reg[16*t +: 16] >= snap_thr_reg[31:16]);
            end
            p_state_reg <= P_IDLE;
        end
        default: begin
        end
    endcase

    if (rst) begin
        p_state_reg <= P_IDLE;
        el_run_reg <= 1'b0;
        el_start_reg <= 1'b0;
        el_valid_reg <= 1'b0;
        sq_start_reg <= 1'b0;
        div_start_reg <= 1'b0;
        res_valid_reg <= 1'b0;
        seq_cnt_reg <= 0;
        res_seq_reg <= 0;
    end
end

assign res_valid = res_valid_reg;
assign res_seq = res_seq_reg;
assign res_n = res_n_reg;
assign res_flags = res_flags_reg;
assign res_mag = res_mag_reg;
assign res_lag = res_lag_reg;
assign res_ratio_ps = res_ps_reg;
assign res_ratio_pm = res_pm_reg;
assign res_detect = res_det_reg;
assign res_enable = res_en_reg;
assign res_code = res_code_reg;

endmodule

`resetall
