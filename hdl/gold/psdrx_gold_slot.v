// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_slot: one code slot of the Gold-code path.
 *
 *  - code generator: two Fibonacci LFSRs (p1 -> u, p2 -> v) per use; a new code index is
 *    prepared in the background (v jumped k steps, one per cycle) and committed at a period
 *    boundary; the lane walks the code backwards two chips per cycle, the electrode pass
 *    forwards one chip per pair of words.  No code memory; LFSR masks from the path.
 *  - all-lag acquisition in the transposed form: for the window of chip m and parity phi
 *    every lag l of that parity gets A[l] += c[(m - l) mod N] * y  (I and Q), two lags per
 *    72-bit word {Q1, I1, Q0, I0}, one memory (1024 x 72 for NMAX = 10), word {phi, q}.
 *    m = 0 writes fresh values; the last window of each parity (m = N-1) also streams the
 *    final powers of that parity's lags (2 per cycle) into the peak detector.
 *  - peak detector: per parity first argmax and the exact max outside l +- 1 (circular),
 *    combined by a serial end check into tau1 (first argmax over the 2N half-chip lags),
 *    the exact max outside +-2 half-chip lags (circular), and the sum of all powers.
 *  - electrode correlators: per channel I/Q at the peak lag over the stored half-chip
 *    words (windows formed by pairing).
 * Model: sim/psdrx/hw/gold.py correlate_period() (peak: peak_metrics_split()).
 */
module psdrx_gold_slot #
(
    // largest supported code degree n (5, 6, 9 or 10)
    parameter NMAX = 10,
    // number of channels
    parameter NCH = 4,
    // window word width (per channel I or Q)
    parameter WW = 17,
    // electrode accumulator width
    parameter EW = 27
)
(
    input  wire                   clk,
    input  wire                   rst,

    /*
     * Configuration (cfg_load starts preparing a code, commit makes it current)
     */
    input  wire                   cfg_load,
    input  wire [3:0]             cfg_n,
    input  wire [10:0]            cfg_index,
    output wire                   pend_ready,
    input  wire                   commit,
    output wire [10:0]            cur_index,

    /*
     * LFSR masks {ones, top, p2 taps, p1 taps} of the pending, current and scanned
     * (previous period's) code degree, shared by all slots (psdrx_gold_path)
     */
    input  wire [4*NMAX-1:0]      msk_pend,
    input  wire [4*NMAX-1:0]      msk_cur,
    input  wire [4*NMAX-1:0]      msk_scan,

    /*
     * Lane control (shared by all slots)
     */
    input  wire                   lane_valid,
    input  wire [NMAX-2:0]        lane_q,
    input  wire                   lane_first_word,
    input  wire                   lane_last_word,
    input  wire                   lane_phase,
    input  wire                   lane_fresh,
    input  wire                   lane_boundary,
    input  wire                   lane_scan,
    input  wire [7:0]             lane_y_i,
    input  wire [7:0]             lane_y_q,

    /*
     * Peak result (valid with pk_done)
     */
    output wire                   pk_done,
    output wire [NMAX:0]          pk_lag,
    output wire [35:0]            pk_peak,
    output wire [35:0]            pk_second,
    output wire [36+NMAX:0]       pk_sum,

    /*
     * Electrode pass: el_start once, then el_valid for the half-chip words h[g],
     * g = -1 (el_first; el_first_zero: h[-1] = 0 after reset), 0, 1, .., 2N-1 (el_last),
     * el_par = g mod 2.  E = sum_m c[m - l1] (h[2m + phi1 - 1] + h[2m + phi1]), i.e. the
     * correlation of the windows w = h[g-1] + h[g] of the peak's parity phi1.
     */
    input  wire                   el_start,
    input  wire                   el_valid,
    input  wire                   el_par,
    input  wire                   el_first,
    input  wire                   el_first_zero,
    input  wire                   el_last,
    input  wire [2*WW*NCH-1:0]    el_w,
    output wire [2*EW*NCH-1:0]    el_acc
);

localparam AWD = 18;                    // accumulator width
localparam WORDS = 1 << (NMAX - 1);     // words per bank
localparam QW = NMAX - 1;               // word address width
localparam SUMW = 37 + NMAX;

initial begin
    if (NMAX != 5 && NMAX != 6 && NMAX != 9 && NMAX != 10) begin
        $error("psdrx_gold_slot: NMAX must be 5, 6, 9 or 10");
        $finish;
    end
    if (NCH < 1 || WW < 2 || EW < WW + NMAX) begin
        $error("psdrx_gold_slot: bad NCH/WW/EW");
        $finish;
    end
end

/*
 * LFSR helpers: state s[j] = a[k+j] (j < n), output a[k] = s[0]
 */
function [NMAX-1:0] ones_of(input [3:0] n);
    integer i;
    begin
        for (i = 0; i < NMAX; i = i + 1) begin
            ones_of[i] = (i < n);
        end
    end
endfunction

// one step forward: a[k+n] = XOR of the taps enters at bit n-1 (top = one-hot bit n-1)
function [NMAX-1:0] fwd(input [NMAX-1:0] s, input [NMAX-1:0] mask, input [NMAX-1:0] top);
    begin
        fwd = (s >> 1) | ({NMAX{^(s & mask)}} & top);
    end
endfunction

// one step back: a[k-1] = a[k+n-1] ^ XOR_{j>=1} c_j a[k-1+j] enters at bit 0
function [NMAX-1:0] bwd(input [NMAX-1:0] s, input [NMAX-1:0] mask, input [NMAX-1:0] top,
                        input [NMAX-1:0] ones);
    begin
        bwd = {s[NMAX-2:0], ^(s & (mask >> 1)) ^ (|(s & top))} & ones;
    end
endfunction

/*
 * Pending code: v jumped k steps from all-ones
 */
reg [3:0] pend_n_reg;
reg [10:0] pend_idx_reg;
reg pend_use_u_reg, pend_use_v_reg;
reg [NMAX-1:0] jump_v_reg;
reg [10:0] jump_rem_reg;
reg jump_busy_reg;

reg [3:0] cur_n_reg;
reg [10:0] cur_idx_reg;
reg cur_use_u_reg, cur_use_v_reg;
reg [NMAX-1:0] cur_init_v_reg;

assign pend_ready = !jump_busy_reg;
assign cur_index = cur_idx_reg;

wire [10:0] cfg_len = (11'd1 << cfg_n) - 11'd1;
wire [NMAX-1:0] p_m2_reg = msk_pend[1*NMAX +: NMAX];
wire [NMAX-1:0] p_top_reg = msk_pend[2*NMAX +: NMAX];
wire [NMAX-1:0] c_m1_reg = msk_cur[0*NMAX +: NMAX];
wire [NMAX-1:0] c_m2_reg = msk_cur[1*NMAX +: NMAX];
wire [NMAX-1:0] c_top_reg = msk_cur[2*NMAX +: NMAX];
wire [NMAX-1:0] c_ones_reg = msk_cur[3*NMAX +: NMAX];
wire [NMAX-1:0] jv1 = fwd(jump_v_reg, p_m2_reg, p_top_reg);

always @(posedge clk) begin
    if (cfg_load) begin
        pend_n_reg <= cfg_n;
        pend_idx_reg <= cfg_index;
        pend_use_u_reg <= cfg_index != cfg_len + 11'd1;
        pend_use_v_reg <= cfg_index != cfg_len;
        jump_v_reg <= ones_of(cfg_n);
        jump_rem_reg <= (cfg_index < cfg_len) ? cfg_index : 11'd0;
        jump_busy_reg <= 1'b1;
    end else if (jump_busy_reg) begin
        if (jump_rem_reg != 0) begin
            jump_v_reg <= jv1;
            jump_rem_reg <= jump_rem_reg - 11'd1;
        end else begin
            jump_busy_reg <= 1'b0;
        end
    end
    if (commit) begin
        cur_n_reg <= pend_n_reg;
        cur_idx_reg <= pend_idx_reg;
        cur_use_u_reg <= pend_use_u_reg;
        cur_use_v_reg <= pend_use_v_reg;
        cur_init_v_reg <= jump_v_reg;
    end
    if (rst) begin
        jump_busy_reg <= 1'b0;
    end
end

/*
 * Stage A: code bits, BRAM read
 */

reg [NMAX-1:0] chip_u_reg, chip_v_reg;
reg [NMAX-1:0] lane_u_reg, lane_v_reg;

wire [NMAX-1:0] chip_u_cur = lane_boundary ? c_ones_reg : chip_u_reg;
wire [NMAX-1:0] chip_v_cur = lane_boundary ? cur_init_v_reg : chip_v_reg;
wire [NMAX-1:0] t0_u = lane_first_word ? chip_u_cur : lane_u_reg;
wire [NMAX-1:0] t0_v = lane_first_word ? chip_v_cur : lane_v_reg;
wire [NMAX-1:0] t1_u = bwd(t0_u, c_m1_reg, c_top_reg, c_ones_reg);
wire [NMAX-1:0] t1_v = bwd(t0_v, c_m2_reg, c_top_reg, c_ones_reg);
wire code0 = (t0_u[0] & cur_use_u_reg) ^ (t0_v[0] & cur_use_v_reg);
wire code1 = (t1_u[0] & cur_use_u_reg) ^ (t1_v[0] & cur_use_v_reg);

// both parities in one memory: word address {phi, q}
(* ram_style = "block" *)
reg [4*AWD-1:0] bank [0:2*WORDS-1];
reg [4*AWD-1:0] rd_reg;

reg a_valid_reg, a_c0_reg, a_c1_reg, a_phase_reg;
reg a_scan_reg, a_first_reg, a_last_reg;
reg [QW-1:0] a_q_reg;
reg [NMAX-1:0] a_u_reg, a_v_reg;

always @(posedge clk) begin
    // m = 0 starts from zero (the period boundary)
    if (lane_fresh) begin
        rd_reg <= {4*AWD{1'b0}};
    end else begin
        rd_reg <= bank[{lane_phase, lane_q}];
    end
    a_valid_reg <= lane_valid;
    if (lane_valid) begin
        lane_u_reg <= bwd(t1_u, c_m1_reg, c_top_reg, c_ones_reg);
        lane_v_reg <= bwd(t1_v, c_m2_reg, c_top_reg, c_ones_reg);
        if (lane_first_word) begin
            if (lane_phase) begin
                chip_u_reg <= fwd(chip_u_cur, c_m1_reg, c_top_reg);
                chip_v_reg <= fwd(chip_v_cur, c_m2_reg, c_top_reg);
            end else begin
                chip_u_reg <= chip_u_cur;
                chip_v_reg <= chip_v_cur;
            end
        end
    end
    a_c0_reg <= code0;
    a_c1_reg <= code1;
    a_phase_reg <= lane_phase;
    a_scan_reg <= lane_scan;
    a_first_reg <= lane_first_word;
    a_last_reg <= lane_last_word;
    a_q_reg <= lane_q;
    a_u_reg <= t0_u;
    a_v_reg <= t0_v;
    if (rst) begin
        a_valid_reg <= 1'b0;
    end
end

/*
 * Stage B: read-modify-write
 */
// a + (neg ? -b : b) as one carry chain: {a, 1} + {b ^ neg, neg}, keep the upper bits
// verilator lint_off UNUSEDSIGNAL
function [AWD-1:0] acc_step(input [AWD-1:0] a, input [AWD-1:0] b, input neg);
    reg [AWD:0] t;   // t[0] is the carry-in position
    begin
        t = {a, 1'b1} + {b ^ {AWD{neg}}, neg};
        acc_step = t[AWD:1];
    end
endfunction
// verilator lint_on UNUSEDSIGNAL

wire [AWD-1:0] y_i_ext = {{(AWD-8){lane_y_i[7]}}, lane_y_i};
wire [AWD-1:0] y_q_ext = {{(AWD-8){lane_y_q[7]}}, lane_y_q};
// the second lag of the last word is l = N (does not exist): it stays 0 from m = 0 on
wire [AWD-1:0] y1_i_ext = a_last_reg ? {AWD{1'b0}} : y_i_ext;
wire [AWD-1:0] y1_q_ext = a_last_reg ? {AWD{1'b0}} : y_q_ext;
wire [4*AWD-1:0] old_w = rd_reg;
wire [AWD-1:0] new_i0 = acc_step(old_w[0*AWD +: AWD], y_i_ext, a_c0_reg);
wire [AWD-1:0] new_q0 = acc_step(old_w[1*AWD +: AWD], y_q_ext, a_c0_reg);
wire [AWD-1:0] new_i1 = acc_step(old_w[2*AWD +: AWD], y1_i_ext, a_c1_reg & !a_last_reg);
wire [AWD-1:0] new_q1 = acc_step(old_w[3*AWD +: AWD], y1_q_ext, a_c1_reg & !a_last_reg);
wire [4*AWD-1:0] new_w = {new_q1, new_i1, new_q0, new_i0};

always @(posedge clk) begin
    if (a_valid_reg) begin
        bank[{a_phase_reg, a_q_reg}] <= new_w;
    end
end

// scan of the final update of each parity (m = N-1): the two lags l = 2q, 2q+1 of the word
// being written; parity 0 is final one half chip before parity 1
reg c_valid_reg, c_first_reg, c_last_reg, c_phase_reg;
reg [QW-1:0] c_q_reg;
reg [NMAX-1:0] c_u_reg, c_v_reg;
reg [4*AWD-1:0] c_v_vals;   // {q1, i1, q0, i0}

always @(posedge clk) begin
    c_valid_reg <= a_valid_reg && a_scan_reg;
    c_first_reg <= a_first_reg;
    c_last_reg <= a_last_reg;
    c_phase_reg <= a_phase_reg;
    c_q_reg <= a_q_reg;
    c_u_reg <= a_u_reg;
    c_v_reg <= a_v_reg;
    c_v_vals <= new_w;
    if (rst) begin
        c_valid_reg <= 1'b0;
    end
end

/*
 * Stage C/D: squares, powers (2 lags per cycle)
 */
reg [2*36-1:0] sq_reg;         // I^2 of the two lags
reg [2*AWD-1:0] qd_reg;        // Q of the two lags, one stage later
reg d_valid_reg, d_first_reg, d_last_reg, d_phase_reg;
reg [QW-1:0] d_q_reg;
reg [NMAX-1:0] d_u_reg, d_v_reg;
reg [2*36-1:0] pw_reg;
reg e_valid_reg, e_first_reg, e_last_reg, e_phase_reg;
reg [QW-1:0] e_q_reg;
reg [NMAX-1:0] e_u_reg, e_v_reg;

// P = I^2 + Q^2 as multiply, then multiply-add (the add fits the DSP48 post-adder)
wire [2*36-1:0] qsq;
genvar gq;
generate
    for (gq = 0; gq < 2; gq = gq + 1) begin : g_qsq
        assign qsq[36*gq +: 36] = $signed(qd_reg[AWD*gq +: AWD]) * $signed(qd_reg[AWD*gq +: AWD]);
    end
endgenerate
integer k;
always @(posedge clk) begin
    for (k = 0; k < 2; k = k + 1) begin
        sq_reg[36*k +: 36] <= $signed(c_v_vals[2*AWD*k +: AWD]) * $signed(c_v_vals[2*AWD*k +: AWD]);
        qd_reg[AWD*k +: AWD] <= c_v_vals[2*AWD*k+AWD +: AWD];
    end
    d_valid_reg <= c_valid_reg;
    d_first_reg <= c_first_reg;
    d_last_reg <= c_last_reg;
    d_phase_reg <= c_phase_reg;
    d_q_reg <= c_q_reg;
    d_u_reg <= c_u_reg;
    d_v_reg <= c_v_reg;
    for (k = 0; k < 2; k = k + 1) begin
        pw_reg[36*k +: 36] <= sq_reg[36*k +: 36] + qsq[36*k +: 36];
    end
    e_valid_reg <= d_valid_reg;
    e_first_reg <= d_first_reg;
    e_last_reg <= d_last_reg;
    e_phase_reg <= d_phase_reg;
    e_q_reg <= d_q_reg;
    e_u_reg <= d_u_reg;
    e_v_reg <= d_v_reg;
    if (rst) begin
        d_valid_reg <= 1'b0;
        e_valid_reg <= 1'b0;
    end
end

/*
 * Stage E: word maximum (first argmax of the two lags) and the sum
 */
reg f_valid_reg, f_first_reg, f_last_reg, f_phase_reg;
reg [QW-1:0] f_q_reg;
reg [NMAX-1:0] f_u_reg, f_v_reg;
reg [35:0] f_a_reg, f_b_reg, f_gm_reg;
reg f_gi_reg;
reg [SUMW-1:0] sum_reg;

always @(posedge clk) begin
    f_valid_reg <= e_valid_reg;
    f_first_reg <= e_first_reg;
    f_last_reg <= e_last_reg;
    f_phase_reg <= e_phase_reg;
    f_q_reg <= e_q_reg;
    f_u_reg <= e_u_reg;
    f_v_reg <= e_v_reg;
    f_a_reg <= pw_reg[0 +: 36];
    f_b_reg <= pw_reg[36 +: 36];
    f_gi_reg <= pw_reg[36 +: 36] > pw_reg[0 +: 36];
    f_gm_reg <= (pw_reg[36 +: 36] > pw_reg[0 +: 36]) ? pw_reg[36 +: 36] : pw_reg[0 +: 36];
    if (e_valid_reg) begin
        sum_reg <= ((e_first_reg && !e_phase_reg) ? {SUMW{1'b0}} : sum_reg) +
                   {{(SUMW-37){1'b0}}, {1'b0, pw_reg[0 +: 36]} + {1'b0, pw_reg[36 +: 36]}};
    end
    if (rst) begin
        f_valid_reg <= 1'b0;
    end
end

/*
 * Stage F: per-parity peak tracker (model: parity_scan)
 *   M, l first argmax; pma1 / pmb1 max of the lags [1, 2q-1] / [1, 2q-3]; pa1, pb the
 *   previous word (pa1 = 0 for lag 0); lx, ly the left part max[1, l-2] as two values;
 *   rgt the right part max[l+2, N-1] (without lag N-1 when l = 0); nb_lo, nb_hi the
 *   circular neighbours; p0 lag 0 (the end check adds it where it is outside l +- 1).
 */
reg [35:0] t_m_reg, t_pma1_reg, t_pmb1_reg, t_pa1_reg, t_pb_reg, t_lx_reg, t_ly_reg;
reg [35:0] t_rgt_reg, t_nblo_reg, t_nbhi_reg, t_p0_reg;
reg [NMAX-1:0] t_l_reg;
reg t_hip_reg;
reg [NMAX-1:0] t_cu_reg, t_cv_reg;

// parity 0 result kept while parity 1 is scanned
reg [35:0] z_m_reg, z_nblo_reg, z_nbhi_reg;
reg [NMAX-1:0] z_l_reg;
reg [NMAX-1:0] z_cu_reg, z_cv_reg;
reg z_cap_reg, end_go_reg;

reg scan_use_u_reg, scan_use_v_reg;
reg [3:0] scan_n_reg;
wire [NMAX-1:0] s_m1_reg = msk_scan[0*NMAX +: NMAX];
wire [NMAX-1:0] s_m2_reg = msk_scan[1*NMAX +: NMAX];
wire [NMAX-1:0] s_top_reg = msk_scan[2*NMAX +: NMAX];
// verilator lint_off UNUSEDSIGNAL
wire msk_unused = ^{msk_pend[0 +: NMAX], msk_pend[3*NMAX +: NMAX], msk_scan[3*NMAX +: NMAX]};
// verilator lint_on UNUSEDSIGNAL

wire t_upd = f_first_reg || (f_gm_reg > t_m_reg);
wire [35:0] t_pma1_e = f_first_reg ? 36'd0 : t_pma1_reg;
wire [35:0] t_pmax_in = f_first_reg ? f_b_reg : f_gm_reg;
// the next word's first lag is P[l+1] after an argmax at a second lag; on the last word
// (b = 0) gm = a = lag N-1, which is the left neighbour of l = 0 (circular)
wire [35:0] t_rgt_in = t_hip_reg ? f_b_reg : f_gm_reg;
wire t_wrap_lo = f_last_reg && (t_l_reg == 0);

always @(posedge clk) begin
    z_cap_reg <= 1'b0;
    end_go_reg <= 1'b0;
    if (f_valid_reg) begin
        if (f_first_reg) begin
            t_p0_reg <= f_a_reg;
        end
        if (f_last_reg) begin
            z_cap_reg <= !f_phase_reg;
            end_go_reg <= f_phase_reg;
        end
        if (f_first_reg && !f_phase_reg) begin
            scan_use_u_reg <= cur_use_u_reg;
            scan_use_v_reg <= cur_use_v_reg;
            scan_n_reg <= cur_n_reg;
        end
        if (t_upd) begin
            t_m_reg <= f_gm_reg;
            t_l_reg <= {f_q_reg, f_gi_reg};
            t_rgt_reg <= 36'd0;
            if (f_gi_reg) begin
                t_lx_reg <= t_pma1_e;
                t_ly_reg <= 36'd0;
                t_nblo_reg <= f_a_reg;
                t_hip_reg <= 1'b1;
                t_cu_reg <= f_u_reg;
                t_cv_reg <= f_v_reg;
            end else begin
                t_lx_reg <= f_first_reg ? 36'd0 : t_pmb1_reg;
                t_ly_reg <= f_first_reg ? 36'd0 : t_pa1_reg;
                t_nblo_reg <= t_pb_reg;
                // l = N-1 (last word): the right neighbour is lag 0
                t_nbhi_reg <= f_last_reg ? t_p0_reg : f_b_reg;
                t_hip_reg <= 1'b0;
                t_cu_reg <= fwd(f_u_reg, c_m1_reg, c_top_reg);
                t_cv_reg <= fwd(f_v_reg, c_m2_reg, c_top_reg);
            end
        end else begin
            if (t_hip_reg) begin
                t_nbhi_reg <= f_a_reg;
                t_hip_reg <= 1'b0;
            end
            if (t_wrap_lo) begin
                t_nblo_reg <= f_a_reg;
            end else if (t_rgt_in > t_rgt_reg) begin
                t_rgt_reg <= t_rgt_in;
            end
        end
        t_pmb1_reg <= t_pma1_e;
        t_pma1_reg <= (t_pmax_in > t_pma1_e) ? t_pmax_in : t_pma1_e;
        t_pa1_reg <= f_first_reg ? 36'd0 : f_a_reg;
        t_pb_reg <= f_b_reg;
    end
    if (z_cap_reg) begin
        z_m_reg <= t_m_reg;
        z_l_reg <= t_l_reg;
        z_nblo_reg <= t_nblo_reg;
        z_nbhi_reg <= t_nbhi_reg;
        z_cu_reg <= t_cu_reg;
        z_cv_reg <= t_cv_reg;
    end
    if (rst) begin
        z_cap_reg <= 1'b0;
        end_go_reg <= 1'b0;
    end
end

/*
 * End check (serial, one comparator; model: combine_parities).
 *  Part A, right after the parity-0 scan (the parity-1 scan starts at least L + 40
 *  cycles later, the timing rule): S0 = max(rgt, lx, ly, lag 0 if outside l +- 1).
 *  Part B, after the parity-1 scan: S1 the same way; the parity of the peak (M first,
 *  ties -> smaller tau = 2l + phi, compared as {M, ~l}); then the second peak as the
 *  maximum of candidates enabled by that parity: the peak's parity contributes its S; the
 *  other parity its M if its argmax is outside the excluded pair {tau1 - 1, tau1 + 1},
 *  else its S and the neighbour of its argmax outside the pair.
 */
localparam XW = 36 + NMAX;
reg [3:0] e_st_reg;
reg e_busy_reg, e_parta_reg, done_reg, e_ph_reg;
reg [XW-1:0] e_acc_reg;
reg [35:0] s0_reg, s1_reg;
reg [35:0] m1_reg, smid_reg;
reg [NMAX:0] tau1_reg;
reg [NMAX-1:0] cap_u_reg, cap_v_reg;

wire [NMAX-1:0] n_len = (({{(NMAX-1){1'b0}}, 1'b1} << scan_n_reg) - 1'b1);   // N
wire [NMAX-1:0] n_m1 = n_len - 1'b1;
wire [NMAX-1:0] n_m2 = n_len - {{(NMAX-2){1'b0}}, 2'd2};
// lag 0 is neither the peak nor a circular neighbour of it (the parity being checked)
wire t_c0 = (t_l_reg >= 2) && (t_l_reg <= n_m2);
// the pair {lo, lo + 1} excluded in the other parity
wire [NMAX-1:0] rs_l = e_ph_reg ? t_l_reg : z_l_reg;
wire [NMAX-1:0] ro_l = e_ph_reg ? z_l_reg : t_l_reg;
wire [NMAX-1:0] pr_lo = e_ph_reg ? rs_l : ((rs_l == 0) ? n_m1 : rs_l - 1'b1);
wire [NMAX-1:0] pr_hi = (pr_lo == n_m1) ? {NMAX{1'b0}} : pr_lo + 1'b1;
wire ro_lo = (ro_l == pr_lo);
wire ro_hi = (ro_l == pr_hi);
wire ro_in = ro_lo || ro_hi;

reg [35:0] e_val;
reg e_en, e_load;
always @* begin
    e_load = 1'b0;
    e_en = 1'b1;
    case (e_st_reg)
        4'd0:  begin e_load = 1'b1; e_val = t_rgt_reg; end
        4'd1:  e_val = t_lx_reg;
        4'd2:  e_val = t_ly_reg;
        4'd3:  begin e_val = t_p0_reg; e_en = t_c0; end
        4'd4:  begin e_load = 1'b1; e_val = z_m_reg; end
        4'd5:  e_val = t_m_reg;
        4'd6:  begin e_load = 1'b1; e_val = s0_reg; e_en = !e_ph_reg || ro_in; end
        4'd7:  begin e_val = s1_reg;     e_en = e_ph_reg || ro_in; end
        4'd8:  begin e_val = z_m_reg;    e_en = e_ph_reg && !ro_in; end
        4'd9:  begin e_val = z_nblo_reg; e_en = e_ph_reg && ro_lo; end
        4'd10: begin e_val = z_nbhi_reg; e_en = e_ph_reg && ro_hi; end
        4'd11: begin e_val = t_m_reg;    e_en = !e_ph_reg && !ro_in; end
        4'd12: begin e_val = t_nblo_reg; e_en = !e_ph_reg && ro_lo; end
        default: begin e_val = t_nbhi_reg; e_en = !e_ph_reg && ro_hi; end
    endcase
end
wire [NMAX-1:0] e_tag = (e_st_reg == 4'd4) ? ~z_l_reg : (e_st_reg == 4'd5) ? ~t_l_reg : {NMAX{1'b0}};
wire [XW-1:0] e_cand = e_en ? {e_val, e_tag} : {XW{1'b0}};
wire [XW-1:0] e_acc_eff = e_load ? {XW{1'b0}} : e_acc_reg;
wire e_gt = e_cand > e_acc_eff;
wire [XW-1:0] e_max = e_gt ? e_cand : e_acc_eff;

always @(posedge clk) begin
    done_reg <= 1'b0;
    if (z_cap_reg || end_go_reg) begin
        e_busy_reg <= 1'b1;
        e_parta_reg <= z_cap_reg;
        e_st_reg <= 4'd0;
    end else if (e_busy_reg) begin
        e_acc_reg <= e_max;
        e_st_reg <= e_st_reg + 1'b1;
        if (e_st_reg == 4'd3 && e_parta_reg) begin
            e_busy_reg <= 1'b0;
            s0_reg <= e_max[XW-1 -: 36];
        end
        if (e_st_reg == 4'd4) begin
            s1_reg <= e_acc_reg[XW-1 -: 36];
        end
        if (e_st_reg == 4'd5) begin
            e_ph_reg <= e_gt;
        end
        if (e_st_reg == 4'd13) begin
            e_busy_reg <= 1'b0;
            done_reg <= 1'b1;
            smid_reg <= e_max[XW-1 -: 36];
            m1_reg <= e_ph_reg ? t_m_reg : z_m_reg;
            tau1_reg <= {rs_l, e_ph_reg};
            cap_u_reg <= e_ph_reg ? t_cu_reg : z_cu_reg;
            cap_v_reg <= e_ph_reg ? t_cv_reg : z_cv_reg;
        end
    end
    if (rst) begin
        e_busy_reg <= 1'b0;
        done_reg <= 1'b0;
    end
end

assign pk_done = done_reg;
assign pk_lag = tau1_reg;
assign pk_peak = m1_reg;
assign pk_second = smid_reg;
assign pk_sum = sum_reg;

/*
 * Electrode pass
 */
reg [NMAX-1:0] el_u_reg, el_v_reg;
reg [2*EW*NCH-1:0] el_acc_reg;
wire el_code = (el_u_reg[0] & scan_use_u_reg) ^ (el_v_reg[0] & scan_use_v_reg);


assign el_acc = el_acc_reg;

// h[-1] counts only for phi1 = 0 (and is 0 in the first period after reset), h[2N-1]
// only for phi1 = 1
wire el_use = !(el_first && (tau1_reg[0] || el_first_zero)) && !(el_last && !tau1_reg[0]);

// acc + (code ? -h : h) as one carry chain per accumulator
wire [(EW+1)*2*NCH-1:0] el_sum;
genvar ge;
generate
    for (ge = 0; ge < 2*NCH; ge = ge + 1) begin : g_el
        assign el_sum[(EW+1)*ge +: EW+1] = {el_acc_reg[EW*ge +: EW], 1'b1} +
            {{(EW-WW){el_w[WW*ge+WW-1] ^ el_code}}, el_w[WW*ge +: WW] ^ {WW{el_code}}, el_code};
    end
endgenerate

always @(posedge clk) begin
    if (el_start) begin
        el_u_reg <= cap_u_reg;
        el_v_reg <= cap_v_reg;
        el_acc_reg <= 0;
    end else if (el_valid) begin
        // the code steps after the second word of each chip's pair
        if (el_par == tau1_reg[0] && !el_first) begin
            el_u_reg <= fwd(el_u_reg, s_m1_reg, s_top_reg);
            el_v_reg <= fwd(el_v_reg, s_m2_reg, s_top_reg);
        end
        if (el_use) begin
            for (k = 0; k < 2*NCH; k = k + 1) begin
                el_acc_reg[EW*k +: EW] <= el_sum[(EW+1)*k+1 +: EW];
            end
        end
    end
end


endmodule

`resetall
