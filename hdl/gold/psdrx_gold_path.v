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
 * result words streamed into the snapshot memory as they are computed, once per code
 * period, closed by the period count (word 0).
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
    // half-chip grid target (GOLD_GRID): at the end of every period the path drops
    // (target - grid) mod SPH input samples; target >= SPH drops nothing (cfg error)
    input  wire [15:0]                cfg_grid_target,

    /*
     * Results: one word per cycle (m_res_valid) for a snapshot memory, word m_res_idx
     * (layout: docs/gold_path.md, = GOLD_RES of the register map); the last word of a
     * period (m_res_last) is word 0, the number of periods published
     */
    output wire                       m_res_valid,
    output wire [7:0]                 m_res_idx,
    output wire [31:0]                m_res_data,
    output wire                       m_res_last,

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
localparam HBW = WW * NCH;             // period buffer entry: half a window word (NCH/2 channels)
localparam SW = WW + 3;                 // channel sum of w
localparam SUMW = 37 + NMAX;

initial begin
    if (NCH != 2 && NCH != 4) begin
        $error("%m: NCH must be 2 or 4 (window halves, result word layout)");
        $finish;
    end
    if (NSLOTS < 1 || NSLOTS > 8) begin
        $error("%m: NSLOTS must be in [1, 8]");
        $finish;
    end
    if (NMAX != 5 && NMAX != 6 && NMAX != 9 && NMAX != 10) begin
        $error("%m: NMAX must be 5, 6, 9 or 10");
        $finish;
    end
end

/*
 * Front end
 */
wire [2*WW*NCH-1:0] fe_data;
wire [2*SW-1:0] fe_sum;
wire [1:0] fe_flags;
wire fe_valid;
wire fe_ready;
// the grid's gate in front of the front end (below): dropped samples are taken, not passed
wire fe_in_valid, fe_in_ready, fe_in_hc_last;

psdrx_gold_frontend #(
    .NCH(NCH), .SPH(SPH), .DC_LOG2(DC_LOG2), .FE_SHIFT(FE_SHIFT), .HW(HW)
) frontend_inst (
    .clk(clk), .rst(rst),
    .s_axis_tdata(s_axis_tdata), .s_axis_tvalid(fe_in_valid), .s_axis_tready(fe_in_ready),
    .s_axis_hc_last(fe_in_hc_last),
    .m_w_data(fe_data), .m_w_sum(fe_sum), .m_w_flags(fe_flags), .m_w_valid(fe_valid),
    .m_w_ready(fe_ready)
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
reg [2*WW*NCH-1:0] w_cur_reg;
reg [2*SW-1:0] ws_cur_reg;                 // {Q, I} channel sums of w[g]
reg [1:0] h_flags_reg;
reg [7:0] y_i_reg, y_q_reg;
reg [QW-1:0] q_reg;
reg commit_reg;
reg [3:0] sticky_reg;
reg ph_reg, fresh_reg, bnd_reg, scan_reg, fin_reg;
reg [NMAX-1:0] m_reg;
// pass 2 of the peak detector: armed by the end of a period, it reads that period's final
// values at the next period's two fresh writes (m = 0), over that period's word count
reg p2_arm_reg;
reg [QW-1:0] p2_lastq_reg, q_end_reg;

wire [NMAX:0] cur_len = ({{NMAX{1'b0}}, 1'b1} << cur_n_reg) - 1'b1;
wire [QW-1:0] cur_lastq = ({{(QW-1){1'b0}}, 1'b1} << (cur_n_reg - 4'd1)) - 1'b1;
wire at_bnd = (hc_reg == 0);
wire commit_now = at_bnd && pend_valid_reg && all_ready && !cfg_req && !slot_load_reg;
wire may_go = !(at_bnd && !have_cfg_reg && !commit_now);
assign fe_ready = (e_state_reg == E_IDLE) && may_go;

// acquisition input: sum over the channels of the windows w[g] = h[g-1] + h[g]
wire signed [SW-1:0] ysum_i = $signed(ws_cur_reg[0 +: SW]);
wire signed [SW-1:0] ysum_q = $signed(ws_cur_reg[SW +: SW]);
wire signed [SW-1:0] ysh_i = ysum_i >>> cur_shift_reg;
wire signed [SW-1:0] ysh_q = ysum_q >>> cur_shift_reg;
wire ysat_i = (ysh_i > 127) || (ysh_i < -128);
wire ysat_q = (ysh_q > 127) || (ysh_q < -128);
wire [7:0] y_i_next = (ysh_i > 127) ? 8'h7f : (ysh_i < -128) ? 8'h80 : ysh_i[7:0];
wire [7:0] y_q_next = (ysh_q > 127) ? 8'h7f : (ysh_q < -128) ? 8'h80 : ysh_q[7:0];

// period buffer: the windows w[g] of the current period, one memory per parity phi of
// g = 2m + phi, entry {m, k} for half k of the word (channels k NCH/2 .. (k+1) NCH/2 - 1),
// written at the lane's first two cycles; the electrode pass reads entry {m, k} of both
reg [HBW-1:0] wbuf0 [0:(2<<NMAX)-1];
reg [HBW-1:0] wbuf1 [0:(2<<NMAX)-1];
reg [NMAX-1:0] el_addr_reg;
reg el_half_reg, el_half_o_reg;
reg [HBW-1:0] el_rd0_reg, el_rd1_reg;

wire buf_we = (e_state_reg == E_LANE) && (q_reg[QW-1:1] == 0);
wire [NMAX:0] buf_wa = {m_reg, q_reg[0]};
wire [HBW-1:0] buf_wd = q_reg[0] ? w_cur_reg[HBW +: HBW] : w_cur_reg[0 +: HBW];
always @(posedge clk) begin
    if (buf_we && !ph_reg) begin
        wbuf0[buf_wa] <= buf_wd;
    end
    if (buf_we && ph_reg) begin
        wbuf1[buf_wa] <= buf_wd;
    end
end

wire lane_valid = (e_state_reg == E_LANE);
wire lane_first = lane_valid && (q_reg == 0);
wire lane_last = lane_valid && (q_reg == cur_lastq);
wire lane_p2 = lane_valid && fresh_reg && p2_arm_reg && (q_reg <= p2_lastq_reg);
wire lane_p2_last = lane_p2 && ph_reg && (q_reg == p2_lastq_reg);

// post-processing state (declared here for the overrun check)
localparam [2:0] P_IDLE = 3'd0, P_PEAK = 3'd1, P_EL = 3'd2, P_SQ = 3'd3, P_DIV = 3'd4,
                 P_PUB = 3'd5, P_FIN = 3'd6, P_CS = 3'd7;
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
                w_cur_reg <= fe_data;
                ws_cur_reg <= fe_sum;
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
            y_i_reg <= y_i_next;
            y_q_reg <= y_q_next;
            sticky_reg <= sticky_reg | {1'b0, ysat_i | ysat_q, h_flags_reg};
            ph_reg <= hc_reg[0];
            m_reg <= hc_reg[NMAX:1];
            fresh_reg <= (hc_reg[NMAX:1] == 0);
            bnd_reg <= (hc_reg == 0);
            scan_reg <= (hc_reg == {cur_len[NMAX-1:0], 1'b0} - 1'b1);
            fin_reg <= (hc_reg[NMAX:1] == cur_len[NMAX-1:0] - 1'b1);
            // a fresh write covers the previous period's words too (pass 2)
            q_end_reg <= ((hc_reg[NMAX:1] == 0) && p2_arm_reg && (p2_lastq_reg > cur_lastq)) ?
                         p2_lastq_reg : cur_lastq;
            q_reg <= 0;
            e_state_reg <= E_LANE;
        end
        default: begin
            if (q_reg == 0) begin
                // the electrode pass of the previous period must have read this entry
                if ((p_state_reg == P_PEAK) || (el_run_reg && m_reg >= el_addr_reg)) begin
                    sticky_reg[3] <= 1'b1;
                end
            end
            q_reg <= q_reg + 1'b1;
            if (q_reg == q_end_reg) begin
                e_state_reg <= E_IDLE;
                hc_reg <= scan_reg ? {(NMAX+1){1'b0}} : hc_reg + 1'b1;
                if (scan_reg) begin
                    p2_arm_reg <= 1'b1;
                    p2_lastq_reg <= cur_lastq;
                end else if (fresh_reg && ph_reg) begin
                    p2_arm_reg <= 1'b0;
                end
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
        sticky_reg <= 0;
        commit_reg <= 1'b0;
        slot_load_reg <= 1'b0;
        p2_arm_reg <= 1'b0;
    end
end

/*
 * Half-chip grid: a period ends when the front end takes the last sample of a half chip
 * while the engine, done with the half chip before (a half chip lasts more than a lane
 * update), stands at the period's last one; the next (target - grid) mod SPH samples are
 * then dropped and the grid is target.  The grid of a period goes to INFO.GRID.
 */
localparam GW = $clog2(SPH + 1);
reg [GW-1:0] g_grid_reg, g_prev_reg, g_drop_reg;
reg g_drop_q_reg, g_err_reg;
// registered inputs of the period end (hc_reg and the target, a register, change thousands
// of cycles before it): the engine at the period's last half chip; the drop
// (target - grid) mod SPH with the target it was computed from
reg g_last_hc_reg, g_k_ok_reg;
reg [GW-1:0] g_k_tgt_reg, g_k_reg;
assign fe_in_valid = s_axis_tvalid && !g_drop_q_reg;
assign s_axis_tready = g_drop_q_reg || fe_in_ready;
wire g_per_end = fe_in_valid && fe_in_ready && fe_in_hc_last && g_last_hc_reg;
wire [GW:0] g_diff = {1'b0, cfg_grid_target[GW-1:0]} - {1'b0, g_grid_reg};
always @(posedge clk) begin
    g_last_hc_reg <= have_cfg_reg && (hc_reg == {cur_len[NMAX-1:0], 1'b0} - 1'b1);
    g_k_reg <= g_diff[GW] ? g_diff[GW-1:0] + SPH[GW-1:0] : g_diff[GW-1:0];
    g_k_tgt_reg <= cfg_grid_target[GW-1:0];
    g_k_ok_reg <= ({16'd0, cfg_grid_target} < SPH);
    if (g_drop_q_reg && s_axis_tvalid) begin
        g_drop_reg <= g_drop_reg - 1'b1;
        g_drop_q_reg <= (g_drop_reg != 1);
    end
    if (g_per_end) begin
        g_prev_reg <= g_grid_reg;
        if (g_k_ok_reg) begin
            g_drop_reg <= g_k_reg;
            g_drop_q_reg <= (g_k_reg != 0);
            g_grid_reg <= g_k_tgt_reg;
        end else begin
            g_err_reg <= 1'b1;
        end
    end
    if (stat_clear) begin
        g_err_reg <= 1'b0;
    end
    if (rst) begin
        g_grid_reg <= 0;
        g_prev_reg <= 0;
        g_drop_reg <= 0;
        g_drop_q_reg <= 1'b0;
        g_err_reg <= 1'b0;
        g_last_hc_reg <= 1'b0;
    end
end

assign stat_flags = {3'b000, cfg_err_reg | g_err_reg, sticky_reg};

/*
 * Slots
 */
wire [NSLOTS-1:0] pk_done, pk2_done;
wire [(NMAX+1)*NSLOTS-1:0] pk_lag;
wire [36*NSLOTS-1:0] pk_peak, pk_second, pk_nb_even, pk_nb_odd;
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
        psdrx_gold_slot #(.NMAX(NMAX), .NCH(NCH), .WW(WW), .EW(EW)) slot_inst (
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
            .lane_p2(lane_p2),
            .lane_p2_last(lane_p2_last),
            .lane_y_i(y_i_reg),
            .lane_y_q(y_q_reg),
            .pk_done(pk_done[g]),
            .pk_lag(pk_lag[(NMAX+1)*g +: NMAX+1]),
            .pk_peak(pk_peak[36*g +: 36]),
            .pk_sum(pk_sum[SUMW*g +: SUMW]),
            .pk2_done(pk2_done[g]),
            .pk_second(pk_second[36*g +: 36]),
            .pk_nb_even(pk_nb_even[36*g +: 36]),
            .pk_nb_odd(pk_nb_odd[36*g +: 36]),
            .el_start(el_start_reg),
            .el_valid(el_valid_reg),
            .el_half(el_half_o_reg),
            .el_w0(el_rd0_reg),
            .el_w1(el_rd1_reg),
            .el_acc(el_acc[2*EW*NCH*g +: 2*EW*NCH])
        );
    end
endgenerate

/*
 * Post-processing: electrode pass, magnitudes, ratios; every result word is sent on the
 * result stream as soon as it is known, word 0 (the period count) last
 */
localparam SIW = (NSLOTS > 1) ? $clog2(NSLOTS) : 1;
localparam CIW = (NCH > 1) ? $clog2(NCH) : 1;
localparam [31:0] PS_LAST32 = NSLOTS - 1;
localparam [31:0] PC_LAST32 = NCH - 1;
localparam [SIW-1:0] PS_LAST = PS_LAST32[SIW-1:0];
localparam [CIW-1:0] PC_LAST = PC_LAST32[CIW-1:0];

reg [3:0] snap_n_reg;
reg [31:0] snap_thr_reg;
reg [NSLOTS-1:0] snap_en_reg;
reg [11*NSLOTS-1:0] snap_code_reg;
reg [7:0] snap_flags_reg;
reg [GW-1:0] snap_grid_reg;
// only slot 0's neighbour powers are published (TRACK_EVEN / TRACK_ODD)
wire unused_track = &{1'b0, pk_nb_even, pk_nb_odd};
reg [NMAX:0] snap_len_reg;

reg [SIW-1:0] ps_reg;          // slot
reg [CIW-1:0] pc_reg;          // channel (P_SQ)
reg dsel_reg;                  // P_DIV: 0 ratio_ps, 1 ratio_pm
reg [1:0] sub_reg;
reg ps_ok_reg;                 // ratio_ps >= thr_ps of the slot being divided
reg [NSLOTS-1:0] det_reg;

reg sq_start_reg;
reg s_have_reg;     // pass 2 of this period is done (second peaks valid)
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

// the selected slot's values and electrode accumulator (I, Q) (AND-OR multiplexers; the
// accumulator in two levels, channel within each slot then slot: one LUT6 per bit and level
// instead of a flat NSLOTS*NCH-way select)
reg [2*EW-1:0] sel_el, sel_ch;
wire [EW-1:0] sel_ei = sel_el[0 +: EW];
wire [EW-1:0] sel_eq = sel_el[EW +: EW];
reg [35:0] sel_m1, sel_s;
reg [SUMW-1:0] sel_sum;
reg [NMAX:0] sel_lag;
reg [10:0] sel_code;
// the channel sum being formed (P_CS), EW + 2 bits for the four channels' accumulators
localparam CSW = EW + 2;
reg [CSW-1:0] cs_i_reg, cs_q_reg;
reg half_done_reg;              // the first half's sums are sent: the pass runs to the end
reg sel_en, sel_det;
integer u, c;
always @* begin
    sel_el = 0;
    sel_ch = 0;
    sel_m1 = 0;
    sel_s = 0;
    sel_sum = 0;
    sel_lag = 0;
    sel_code = 0;
    sel_en = 1'b0;
    sel_det = 1'b0;
    for (u = 0; u < NSLOTS; u = u + 1) begin
        sel_ch = 0;
        for (c = 0; c < NCH; c = c + 1) begin
            sel_ch = sel_ch | (el_acc[2*EW*(u*NCH+c) +: 2*EW] & {(2*EW){pc_reg == c[CIW-1:0]}});
        end
        sel_el = sel_el | (sel_ch & {(2*EW){ps_reg == u[SIW-1:0]}});
        sel_m1 = sel_m1 | (pk_peak[36*u +: 36] & {36{ps_reg == u[SIW-1:0]}});
        sel_s = sel_s | (pk_second[36*u +: 36] & {36{ps_reg == u[SIW-1:0]}});
        sel_sum = sel_sum | (pk_sum[SUMW*u +: SUMW] & {SUMW{ps_reg == u[SIW-1:0]}});
        sel_lag = sel_lag | (pk_lag[(NMAX+1)*u +: NMAX+1] & {(NMAX+1){ps_reg == u[SIW-1:0]}});
        sel_code = sel_code | (snap_code_reg[11*u +: 11] & {11{ps_reg == u[SIW-1:0]}});
        sel_en = sel_en | (snap_en_reg[u] & (ps_reg == u[SIW-1:0]));
        sel_det = sel_det | (det_reg[u] & (ps_reg == u[SIW-1:0]));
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
// ratios are 0 when M1 = 0
wire [15:0] div_qz = (sel_m1 == 0) ? 16'd0 : div_q;
// |E| (E >= -2^(EW-1) + 1: E is a sum of N < 2^NMAX words of WW bits, EW >= WW + NMAX)
wire [EW-1:0] abs_ei = sel_ei[EW-1] ? (~sel_ei + 1'b1) : sel_ei;
wire [EW-1:0] abs_eq = sel_eq[EW-1] ? (~sel_eq + 1'b1) : sel_eq;
wire [EW:0] sq_bits = {1'b0, sq_ai_reg & {EW{sq_ai_reg[sq_k_reg]}}} +
                      {1'b0, sq_aq_reg & {EW{sq_aq_reg[sq_k_reg]}}};

// result stream words: slot s at 8'h40 + 16 s (MAG[c] LO / HI at 2c / 2c + 1, PEAK_LAG 8,
// PEAK2 9, PEAK_MEAN 10, DET 11 (code index in bits 26:16), SUM_I 12, SUM_Q 13, HALF_I 14,
// HALF_Q 15), INFO 1, SEQ 0 (last)
wire [7:0] slot_base = 8'h40 + {{(4-SIW){1'b0}}, ps_reg, 4'd0};
wire [7:0] mag_idx = slot_base + {{(7-CIW){1'b0}}, pc_reg, 1'b0};

reg m_valid_reg, m_last_reg;
reg [7:0] m_idx_reg;
reg [31:0] m_data_reg;
reg [31:0] seq_cnt_reg;

integer t;
always @(posedge clk) begin
    el_start_reg <= 1'b0;
    el_valid_reg <= 1'b0;
    sq_start_reg <= 1'b0;
    div_start_reg <= 1'b0;
    m_valid_reg <= 1'b0;
    m_last_reg <= 1'b0;
    if (&pk2_done) begin
        s_have_reg <= 1'b1;
    end

    // the period snapshot is taken when the scan update starts
    if (e_state_reg == E_LANE && scan_reg && q_reg == 0) begin
        snap_n_reg <= cur_n_reg;
        snap_len_reg <= cur_len;
        snap_thr_reg <= cur_thr_reg;
        snap_en_reg <= cur_en_reg;
        snap_code_reg <= cur_index;
        snap_flags_reg <= {3'b000, cfg_err_reg | g_err_reg, sticky_reg};
        snap_grid_reg <= g_prev_reg;
        p_state_reg <= P_PEAK;
    end

    case (p_state_reg)
        P_PEAK: begin
            if (&pk_done) begin
                el_start_reg <= 1'b1;
                el_addr_reg <= 0;
                el_half_reg <= 1'b0;
                el_run_reg <= 1'b1;
                half_done_reg <= 1'b0;
                p_state_reg <= P_EL;
            end
        end
        P_EL: begin
            // both halves of the windows of chip m = 0 .. N-1, both parities at once
            if (el_run_reg) begin
                el_valid_reg <= 1'b1;
                el_half_o_reg <= el_half_reg;
                el_rd0_reg <= wbuf0[{el_addr_reg, el_half_reg}];
                el_rd1_reg <= wbuf1[{el_addr_reg, el_half_reg}];
                el_half_reg <= !el_half_reg;
                if (el_half_reg) begin
                    el_addr_reg <= el_addr_reg + 1'b1;
                    // stop after the last chip, and once after chip M - 1 = N >> 1 (the
                    // period's first half: P_CS sends its channel sums)
                    if ({1'b0, el_addr_reg} == snap_len_reg - 1'b1 ||
                        (!half_done_reg && {1'b0, el_addr_reg} == (snap_len_reg >> 1))) begin
                        el_run_reg <= 1'b0;
                    end
                end
            end else if (!el_valid_reg) begin
                ps_reg <= 0;
                pc_reg <= 0;
                sub_reg <= 0;
                p_state_reg <= P_CS;
            end
        end
        P_CS: begin
            // the channel sum of each slot's electrode accumulators, one channel per cycle,
            // sent as soon as it is known: at the pause after the period's first half as
            // HALF_I, HALF_Q (words 14, 15), after the last chip as SUM_I, SUM_Q (12, 13)
            case (sub_reg)
                2'd0: begin
                    cs_i_reg <= ((pc_reg == 0) ? {CSW{1'b0}} : cs_i_reg) +
                                {{(CSW-EW){sel_ei[EW-1]}}, sel_ei};
                    cs_q_reg <= ((pc_reg == 0) ? {CSW{1'b0}} : cs_q_reg) +
                                {{(CSW-EW){sel_eq[EW-1]}}, sel_eq};
                    if (pc_reg == PC_LAST) begin
                        pc_reg <= 0;
                        sub_reg <= 2'd1;
                    end else begin
                        pc_reg <= pc_reg + 1'b1;
                    end
                end
                2'd1: begin
                    m_valid_reg <= 1'b1;
                    m_idx_reg <= slot_base + (half_done_reg ? 8'd12 : 8'd14);
                    m_data_reg <= {{(32-CSW){cs_i_reg[CSW-1]}}, cs_i_reg};
                    sub_reg <= 2'd2;
                end
                default: begin
                    m_valid_reg <= 1'b1;
                    m_idx_reg <= slot_base + (half_done_reg ? 8'd13 : 8'd15);
                    m_data_reg <= {{(32-CSW){cs_q_reg[CSW-1]}}, cs_q_reg};
                    sub_reg <= 2'd0;
                    if (ps_reg == PS_LAST) begin
                        ps_reg <= 0;
                        if (half_done_reg) begin
                            p_state_reg <= P_SQ;
                        end else begin
                            half_done_reg <= 1'b1;
                            el_run_reg <= 1'b1;
                            p_state_reg <= P_EL;
                        end
                    end else begin
                        ps_reg <= ps_reg + 1'b1;
                    end
                end
            endcase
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
                2'd2: begin
                    if (sq_done) begin
                        m_valid_reg <= 1'b1;
                        m_idx_reg <= mag_idx;
                        m_data_reg <= {{(32-MW){1'b0}}, sq_root};
                        sub_reg <= 2'd3;
                    end
                end
                default: begin
                    m_valid_reg <= 1'b1;
                    m_idx_reg <= mag_idx + 8'd1;
                    m_data_reg <= 32'd0;
                    sub_reg <= 2'd0;
                    if (pc_reg == PC_LAST) begin
                        pc_reg <= 0;
                        if (ps_reg == PS_LAST) begin
                            ps_reg <= 0;
                            dsel_reg <= 1'b0;
                            p_state_reg <= P_DIV;
                        end else begin
                            ps_reg <= ps_reg + 1'b1;
                        end
                    end else begin
                        pc_reg <= pc_reg + 1'b1;
                    end
                end
            endcase
        end
        P_DIV: begin
            case (sub_reg)
                2'd0: if (s_have_reg) begin
                    if (dsel_reg) begin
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
                        m_valid_reg <= 1'b1;
                        m_idx_reg <= slot_base + (dsel_reg ? 8'd10 : 8'd9);
                        m_data_reg <= {16'd0, div_qz};
                        if (!dsel_reg) begin
                            ps_ok_reg <= div_qz >= snap_thr_reg[15:0];
                        end
                        for (t = 0; t < NSLOTS; t = t + 1) begin
                            if (dsel_reg && ps_reg == t[SIW-1:0]) begin
                                det_reg[t] <= snap_en_reg[t] && ps_ok_reg &&
                                              (div_qz >= snap_thr_reg[31:16]);
                            end
                        end
                        sub_reg <= 2'd0;
                        dsel_reg <= !dsel_reg;
                        if (dsel_reg) begin
                            if (ps_reg == PS_LAST) begin
                                ps_reg <= 0;
                                p_state_reg <= P_PUB;
                            end else begin
                                ps_reg <= ps_reg + 1'b1;
                            end
                        end
                    end
                end
            endcase
        end
        P_PUB: begin
            // per slot PEAK_LAG, DET (with the code index)
            m_valid_reg <= 1'b1;
            if (sub_reg == 2'd0) begin
                m_idx_reg <= slot_base + 8'd8;
                m_data_reg <= {{(31-NMAX){1'b0}}, sel_lag};
                sub_reg <= 2'd1;
            end else begin
                m_idx_reg <= slot_base + 8'd11;
                m_data_reg <= {5'd0, sel_code, 14'd0, sel_en, sel_det};
                sub_reg <= 2'd0;
                if (ps_reg == PS_LAST) begin
                    p_state_reg <= P_FIN;
                end else begin
                    ps_reg <= ps_reg + 1'b1;
                end
            end
        end
        P_FIN: begin
            // slot 0's TRACK_EVEN, TRACK_ODD, INFO, then SEQ (the number of periods
            // published) as the last word
            m_valid_reg <= 1'b1;
            if (sub_reg == 2'd0) begin
                m_idx_reg <= 8'd2;
                m_data_reg <= pk_nb_even[35:4];   // TRACK_EVEN
                sub_reg <= 2'd1;
            end else if (sub_reg == 2'd1) begin
                m_idx_reg <= 8'd3;
                m_data_reg <= pk_nb_odd[35:4];    // TRACK_ODD
                sub_reg <= 2'd2;
            end else if (sub_reg == 2'd2) begin
                m_idx_reg <= 8'd1;
                m_data_reg <= {{(16-GW){1'b0}}, snap_grid_reg, snap_flags_reg, 4'd0, snap_n_reg};
                sub_reg <= 2'd3;
            end else begin
                m_idx_reg <= 8'd0;
                m_data_reg <= seq_cnt_reg + 1'b1;
                m_last_reg <= 1'b1;
                seq_cnt_reg <= seq_cnt_reg + 1'b1;
                s_have_reg <= 1'b0;
                sub_reg <= 2'd0;
                p_state_reg <= P_IDLE;
            end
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
        m_valid_reg <= 1'b0;
        m_last_reg <= 1'b0;
        s_have_reg <= 1'b0;
        seq_cnt_reg <= 0;
    end
end

assign m_res_valid = m_valid_reg;
assign m_res_idx = m_idx_reg;
assign m_res_data = m_data_reg;
assign m_res_last = m_last_reg;

endmodule

`resetall
