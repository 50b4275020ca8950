// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_slot: one code slot of the Gold-code path.
 *
 *  - code generator: two Fibonacci LFSRs (p1 -> u, p2 -> v) per use; a new code index is
 *    prepared in the background (v jumped k steps, 4 per cycle) and committed at a period
 *    boundary; the lane walks the code backwards two chips per cycle, the electrode pass
 *    forwards one chip per cycle.  No code memory.
 *  - all-lag acquisition in the transposed form: for the window of chip m and parity phi
 *    every lag l of that parity gets A[l] += c[(m - l) mod N] * y  (I and Q), two lags per
 *    72-bit word {Q1, I1, Q0, I0}, one bank (512 x 72 BRAM for NMAX = 10) per parity.
 *    m = 0 writes fresh values; the last window of a period (phi = 1, m = N-1) also streams
 *    the final powers of all 2N half-chip lags (4 per cycle) into the peak detector.
 *  - peak detector: first argmax, exact max outside +-2 half-chip lags (circular), sum.
 *  - electrode correlators: per channel I/Q at the peak lag over the stored windows.
 * Model: sim/psdrx/hw/gold.py correlate_period().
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
     * Electrode pass (el_start once, then el_valid for the windows of chip m = 0..N-1,
     * even (el_par = 0) then odd (el_par = 1); only the peak's parity is accumulated)
     */
    input  wire                   el_start,
    input  wire                   el_valid,
    input  wire                   el_par,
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
function [NMAX-1:0] mask_of(input [3:0] n, input p2);
    reg [9:0] m;
    begin
        case (n)
            4'd5:    m = p2 ? 10'b00000_11101 : 10'b00000_00101;
            4'd6:    m = p2 ? 10'b0000_100111 : 10'b0000_000011;
            4'd9:    m = p2 ? 10'b0_001011001 : 10'b0_000010001;
            default: m = p2 ? 10'b1101001101  : 10'b0000001001;
        endcase
        mask_of = m[NMAX-1:0];
    end
endfunction

function [NMAX-1:0] ones_of(input [3:0] n);
    integer i;
    begin
        for (i = 0; i < NMAX; i = i + 1) begin
            ones_of[i] = (i < n);
        end
    end
endfunction

function [NMAX-1:0] top_of(input [3:0] n);
    integer i;
    begin
        for (i = 0; i < NMAX; i = i + 1) begin
            top_of[i] = (i[3:0] == n - 4'd1);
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
reg [NMAX-1:0] p_m1_reg, p_m2_reg, p_top_reg, p_ones_reg;
reg [NMAX-1:0] c_m1_reg, c_m2_reg, c_top_reg, c_ones_reg;
wire [NMAX-1:0] jv1 = fwd(jump_v_reg, p_m2_reg, p_top_reg);
wire [NMAX-1:0] jv4 = fwd(fwd(fwd(jv1, p_m2_reg, p_top_reg), p_m2_reg, p_top_reg), p_m2_reg, p_top_reg);

always @(posedge clk) begin
    if (cfg_load) begin
        pend_n_reg <= cfg_n;
        pend_idx_reg <= cfg_index;
        pend_use_u_reg <= cfg_index != cfg_len + 11'd1;
        pend_use_v_reg <= cfg_index != cfg_len;
        jump_v_reg <= ones_of(cfg_n);
        p_m1_reg <= mask_of(cfg_n, 1'b0);
        p_m2_reg <= mask_of(cfg_n, 1'b1);
        p_top_reg <= top_of(cfg_n);
        p_ones_reg <= ones_of(cfg_n);
        jump_rem_reg <= (cfg_index < cfg_len) ? cfg_index : 11'd0;
        jump_busy_reg <= 1'b1;
    end else if (jump_busy_reg) begin
        if (jump_rem_reg >= 11'd4) begin
            jump_v_reg <= jv4;
            jump_rem_reg <= jump_rem_reg - 11'd4;
        end else if (jump_rem_reg != 0) begin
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
        c_m1_reg <= p_m1_reg;
        c_m2_reg <= p_m2_reg;
        c_top_reg <= p_top_reg;
        c_ones_reg <= p_ones_reg;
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

(* ram_style = "block" *)
reg [4*AWD-1:0] bank0 [0:WORDS-1];
(* ram_style = "block" *)
reg [4*AWD-1:0] bank1 [0:WORDS-1];
reg [4*AWD-1:0] rd0_reg, rd1_reg;

reg a_valid_reg, a_c0_reg, a_c1_reg, a_phase_reg;
reg a_fresh_reg, a_scan_reg, a_first_reg, a_last_reg;
reg [QW-1:0] a_q_reg;
reg [NMAX-1:0] a_u_reg, a_v_reg;

always @(posedge clk) begin
    rd0_reg <= bank0[lane_q];
    rd1_reg <= bank1[lane_q];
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
    a_fresh_reg <= lane_fresh;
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
wire [4*AWD-1:0] old_w = a_fresh_reg ? {4*AWD{1'b0}} : (a_phase_reg ? rd1_reg : rd0_reg);
wire [AWD-1:0] new_i0 = acc_step(old_w[0*AWD +: AWD], y_i_ext, a_c0_reg);
wire [AWD-1:0] new_q0 = acc_step(old_w[1*AWD +: AWD], y_q_ext, a_c0_reg);
wire [AWD-1:0] new_i1 = acc_step(old_w[2*AWD +: AWD], y_i_ext, a_c1_reg);
wire [AWD-1:0] new_q1 = acc_step(old_w[3*AWD +: AWD], y_q_ext, a_c1_reg);
wire [4*AWD-1:0] new_w = {new_q1, new_i1, new_q0, new_i0};

always @(posedge clk) begin
    if (a_valid_reg && !a_phase_reg) begin
        bank0[a_q_reg] <= new_w;
    end
    if (a_valid_reg && a_phase_reg) begin
        bank1[a_q_reg] <= new_w;
    end
end

// scan: p0 = even lag 2q (tau 4q), p1 = odd lag 2q (4q+1), p2 = even 2q+1, p3 = odd 2q+1
reg c_valid_reg, c_first_reg, c_last_reg;
reg [QW-1:0] c_q_reg;
reg [NMAX-1:0] c_u_reg, c_v_reg;
reg [8*AWD-1:0] c_v_vals;   // {q3,i3,q2,i2,q1,i1,q0,i0}

always @(posedge clk) begin
    c_valid_reg <= a_valid_reg && a_scan_reg;
    c_first_reg <= a_first_reg;
    c_last_reg <= a_last_reg;
    c_q_reg <= a_q_reg;
    c_u_reg <= a_u_reg;
    c_v_reg <= a_v_reg;
    c_v_vals[0*AWD +: 2*AWD] <= rd0_reg[0 +: 2*AWD];
    c_v_vals[2*AWD +: 2*AWD] <= new_w[0 +: 2*AWD];
    // the second lag of the last word is l = N (does not exist): power 0
    c_v_vals[4*AWD +: 2*AWD] <= a_last_reg ? {2*AWD{1'b0}} : rd0_reg[2*AWD +: 2*AWD];
    c_v_vals[6*AWD +: 2*AWD] <= a_last_reg ? {2*AWD{1'b0}} : new_w[2*AWD +: 2*AWD];
    if (rst) begin
        c_valid_reg <= 1'b0;
    end
end

/*
 * Stage C/D: squares, powers
 */
reg [4*36-1:0] sq_reg;         // I^2 of the four lags
reg [4*AWD-1:0] qd_reg;        // Q of the four lags, one stage later
reg d_valid_reg, d_first_reg, d_last_reg;
reg [QW-1:0] d_q_reg;
reg [NMAX-1:0] d_u_reg, d_v_reg;
reg [4*36-1:0] pw_reg;
reg e_valid_reg, e_first_reg, e_last_reg;
reg [QW-1:0] e_q_reg;
reg [NMAX-1:0] e_u_reg, e_v_reg;

// P = I^2 + Q^2 as multiply, then multiply-add (the add fits the DSP48 post-adder)
wire [4*36-1:0] qsq;
genvar gq;
generate
    for (gq = 0; gq < 4; gq = gq + 1) begin : g_qsq
        assign qsq[36*gq +: 36] = $signed(qd_reg[AWD*gq +: AWD]) * $signed(qd_reg[AWD*gq +: AWD]);
    end
endgenerate
integer k;
always @(posedge clk) begin
    for (k = 0; k < 4; k = k + 1) begin
        sq_reg[36*k +: 36] <= $signed(c_v_vals[2*AWD*k +: AWD]) * $signed(c_v_vals[2*AWD*k +: AWD]);
        qd_reg[AWD*k +: AWD] <= c_v_vals[2*AWD*k+AWD +: AWD];
    end
    d_valid_reg <= c_valid_reg;
    d_first_reg <= c_first_reg;
    d_last_reg <= c_last_reg;
    d_q_reg <= c_q_reg;
    d_u_reg <= c_u_reg;
    d_v_reg <= c_v_reg;
    for (k = 0; k < 4; k = k + 1) begin
        pw_reg[36*k +: 36] <= sq_reg[36*k +: 36] + qsq[36*k +: 36];
    end
    e_valid_reg <= d_valid_reg;
    e_first_reg <= d_first_reg;
    e_last_reg <= d_last_reg;
    e_q_reg <= d_q_reg;
    e_u_reg <= d_u_reg;
    e_v_reg <= d_v_reg;
    if (rst) begin
        d_valid_reg <= 1'b0;
        e_valid_reg <= 1'b0;
    end
end

/*
 * Stage E: group maximum (first argmax of the four)
 */
wire [35:0] p0 = pw_reg[0 +: 36];
wire [35:0] p1 = pw_reg[36 +: 36];
wire [35:0] p2 = pw_reg[72 +: 36];
wire [35:0] p3 = pw_reg[108 +: 36];
wire sel01 = p1 > p0;
wire sel23 = p3 > p2;
wire [35:0] m01 = sel01 ? p1 : p0;
wire [35:0] m23 = sel23 ? p3 : p2;
wire selh = m23 > m01;

reg f_valid_reg, f_first_reg, f_last_reg;
reg [QW-1:0] f_q_reg;
reg [NMAX-1:0] f_u_reg, f_v_reg;
reg [4*36-1:0] f_pw_reg;
reg [35:0] f_gmax_reg;
reg [1:0] f_gj_reg;
reg [37:0] f_gsum_reg;

always @(posedge clk) begin
    f_valid_reg <= e_valid_reg;
    f_first_reg <= e_first_reg;
    f_last_reg <= e_last_reg;
    f_q_reg <= e_q_reg;
    f_u_reg <= e_u_reg;
    f_v_reg <= e_v_reg;
    f_pw_reg <= pw_reg;
    f_gmax_reg <= selh ? m23 : m01;
    f_gj_reg <= selh ? {1'b1, sel23} : {1'b0, sel01};
    f_gsum_reg <= {2'b00, p0} + {2'b00, p1} + {2'b00, p2} + {2'b00, p3};
    if (rst) begin
        f_valid_reg <= 1'b0;
    end
end

/*
 * Stage F: peak tracker
 */
reg [35:0] m1_reg;
reg [NMAX:0] tau1_reg;
reg [QW-1:0] q1_reg;
reg [35:0] smid_reg, pm_run_reg, gm_d1_reg;
reg [SUMW-1:0] sum_reg;
reg [4*36-1:0] g_prev_reg, g_pk_reg, g_next_reg, g_0_reg, g_l_reg;
reg [4*36-1:0] g_hist_reg;
reg [QW-1:0] last_q_reg;
reg has_prev_reg, has_next_reg, need_next_reg;
reg [NMAX-1:0] cap_u_reg, cap_v_reg;
reg scan_use_u_reg, scan_use_v_reg;
reg [3:0] scan_n_reg;
reg [NMAX-1:0] s_m1_reg, s_m2_reg, s_top_reg;

// end check of the 20 candidates of the five captured groups
reg chk_busy_reg;
reg [4:0] chk_cnt_reg;
reg done_reg;

wire upd = f_first_reg || (f_gmax_reg > m1_reg);
wire [QW+1:0] q_plus2 = {2'b00, q1_reg} + 2;

always @(posedge clk) begin
    done_reg <= 1'b0;
    if (f_valid_reg) begin
        g_hist_reg <= f_pw_reg;
        gm_d1_reg <= f_gmax_reg;
        if (f_first_reg) begin
            pm_run_reg <= 0;
            g_0_reg <= f_pw_reg;
            sum_reg <= {{(SUMW-38){1'b0}}, f_gsum_reg};
            scan_use_u_reg <= cur_use_u_reg;
            scan_use_v_reg <= cur_use_v_reg;
            scan_n_reg <= cur_n_reg;
            s_m1_reg <= c_m1_reg;
            s_m2_reg <= c_m2_reg;
            s_top_reg <= c_top_reg;
        end else begin
            sum_reg <= sum_reg + {{(SUMW-38){1'b0}}, f_gsum_reg};
            if (f_q_reg >= 2 && gm_d1_reg > pm_run_reg) begin
                pm_run_reg <= gm_d1_reg;
            end
        end
        if (upd) begin
            m1_reg <= f_gmax_reg;
            tau1_reg <= {f_q_reg, f_gj_reg};
            q1_reg <= f_q_reg;
            g_pk_reg <= f_pw_reg;
            g_prev_reg <= g_hist_reg;
            has_prev_reg <= !f_first_reg;
            has_next_reg <= 1'b0;
            need_next_reg <= 1'b1;
            smid_reg <= f_first_reg ? 36'd0 : pm_run_reg;
            if (f_gj_reg[1]) begin
                cap_u_reg <= f_u_reg;
                cap_v_reg <= f_v_reg;
            end else begin
                cap_u_reg <= fwd(f_u_reg, c_m1_reg, c_top_reg);
                cap_v_reg <= fwd(f_v_reg, c_m2_reg, c_top_reg);
            end
        end else begin
            if (need_next_reg) begin
                g_next_reg <= f_pw_reg;
                has_next_reg <= 1'b1;
                need_next_reg <= 1'b0;
            end
            if (!f_last_reg && {2'b00, f_q_reg} >= q_plus2 && f_gmax_reg > smid_reg) begin
                smid_reg <= f_gmax_reg;
            end
        end
        if (f_last_reg) begin
            g_l_reg <= f_pw_reg;
            last_q_reg <= f_q_reg;
            chk_busy_reg <= 1'b1;
            chk_cnt_reg <= 0;
        end
    end else if (chk_busy_reg) begin
        if (cand_ok && cand_val > smid_reg) begin
            smid_reg <= cand_val;
        end
        chk_cnt_reg <= chk_cnt_reg + 1'b1;
        if (chk_cnt_reg == 5'd19) begin
            chk_busy_reg <= 1'b0;
            done_reg <= 1'b1;
        end
    end
    if (rst) begin
        chk_busy_reg <= 1'b0;
        done_reg <= 1'b0;
        need_next_reg <= 1'b0;
    end
end

// candidate chk_cnt: group chk_cnt[4:2] (prev, peak, next, first, last), lag chk_cnt[1:0]
reg [4*36-1:0] cand_grp;
reg [QW-1:0] cand_q;
reg cand_present;
always @* begin
    case (chk_cnt_reg[4:2])
        3'd0:    begin cand_grp = g_prev_reg; cand_q = q1_reg - 1'b1; cand_present = has_prev_reg; end
        3'd1:    begin cand_grp = g_pk_reg;   cand_q = q1_reg;        cand_present = 1'b1; end
        3'd2:    begin cand_grp = g_next_reg; cand_q = q1_reg + 1'b1; cand_present = has_next_reg; end
        3'd3:    begin cand_grp = g_0_reg;    cand_q = {QW{1'b0}};    cand_present = 1'b1; end
        default: begin cand_grp = g_l_reg;    cand_q = last_q_reg;    cand_present = 1'b1; end
    endcase
end
reg [35:0] cand_val;
always @* begin
    case (chk_cnt_reg[1:0])
        2'd0:    cand_val = cand_grp[0 +: 36];
        2'd1:    cand_val = cand_grp[36 +: 36];
        2'd2:    cand_val = cand_grp[72 +: 36];
        default: cand_val = cand_grp[108 +: 36];
    endcase
end
wire [NMAX:0] cand_tau = {cand_q, chk_cnt_reg[1:0]};
wire [NMAX:0] nlags = (({{NMAX{1'b0}}, 1'b1} << (scan_n_reg + 4'd1)) - {{(NMAX-1){1'b0}}, 2'd2});
wire [NMAX:0] cand_d = (cand_tau > tau1_reg) ? cand_tau - tau1_reg : tau1_reg - cand_tau;
wire [NMAX:0] cand_dw = nlags - cand_d;
wire cand_far = (cand_d > 2) && (cand_dw > 2);
wire cand_ok = cand_present && (cand_tau < nlags) && cand_far;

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

// acc + (code ? -w : w) as one carry chain per accumulator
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
        if (el_par) begin
            el_u_reg <= fwd(el_u_reg, s_m1_reg, s_top_reg);
            el_v_reg <= fwd(el_v_reg, s_m2_reg, s_top_reg);
        end
        for (k = 0; k < 2*NCH; k = k + 1) begin
            if (el_par == tau1_reg[0]) begin
                el_acc_reg[EW*k +: EW] <= el_sum[(EW+1)*k+1 +: EW];
            end
        end
    end
end


endmodule

`resetall
