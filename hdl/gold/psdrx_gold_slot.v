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
 *    m = 0 writes fresh values.
 *  - peak, pass 1: the last window of each parity (m = N-1) streams the final powers of that
 *    parity's lags (2 per cycle) into the first-argmax tracker (tau1, M1) and the sum.
 *  - peak, pass 2: the write port reads first, so the next period's fresh writes (m = 0)
 *    return every lag's final value once more; their powers, with the lags within +-2 half
 *    chips of tau1 masked, give the exact second peak S, and the masked neighbours
 *    tau1 -+ 1 give their powers by lane (the grid tracking loop's discriminator).
 *  - electrode correlators: per channel I/Q at the peak lag over the stored windows of the
 *    peak's parity, 4 multiply-adds (one DSP48E1 each) for the 8 accumulators
 *    (two-register rings).
 * Model: sim/psdrx/hw/gold.py correlate_period() (peak: peak_metrics()).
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
    input  wire                   lane_scan,       // final update (m = N-1): pass 1
    input  wire                   lane_p2,         // fresh write of a word pass 2 reads
    input  wire                   lane_p2_last,    // its last word (parity 1)
    input  wire [7:0]             lane_y_i,
    input  wire [7:0]             lane_y_q,

    /*
     * Peak result: pass 1 (pk_done: lag, peak, sum), pass 2 (pk2_done: second peak); each
     * stays valid until the same pass of the next period
     */
    output wire                   pk_done,
    output wire [NMAX:0]          pk_lag,
    output wire [35:0]            pk_peak,
    output wire [36+NMAX:0]       pk_sum,
    output wire                   pk2_done,
    output wire [35:0]            pk_second,
    // the powers of the peak's neighbours tau1 -+ 1 read in pass 2 (valid with pk2_done),
    // by the parity of their chip lag l: pk_nb_even the even l, pk_nb_odd the odd l (the
    // two neighbours' chip lags are consecutive, one of each parity; at tau1 = 0 and 2N - 1,
    // where they are N - 1 and 0, both even: pk_nb_even holds lag N - 1's, pk_nb_odd 0)
    output wire [35:0]            pk_nb_even,
    output wire [35:0]            pk_nb_odd,

    /*
     * Electrode pass: el_start once, then el_valid for half el_half = 0, 1 of the windows
     * w[2m] (el_w0) and w[2m + 1] (el_w1) of chip m = 0 .. N-1 (2N cycles in a row).
     * E = sum_m c[(m - l1) mod N] w[2m + phi1], the windows of the peak's parity phi1.
     */
    input  wire                   el_start,
    input  wire                   el_valid,
    input  wire                   el_half,
    input  wire [WW*NCH-1:0]      el_w0,
    input  wire [WW*NCH-1:0]      el_w1,
    output wire [2*EW*NCH-1:0]    el_acc
);

localparam AWD = 18;                    // accumulator width
localparam WORDS = 1 << (NMAX - 1);     // words per bank
localparam QW = NMAX - 1;               // word address width
localparam SUMW = 37 + NMAX;

initial begin
    if (NMAX != 5 && NMAX != 6 && NMAX != 9 && NMAX != 10) begin
        $error("%m: NMAX must be 5, 6, 9 or 10");
        $finish;
    end
    if ((NCH != 2 && NCH != 4) || WW < 2 || EW < WW + NMAX) begin
        $error("%m: bad NCH/WW/EW");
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

// both parities in one memory: word address {phi, q}; read port (lane) and a write port
// that reads first (pass 2)
(* ram_style = "block" *)
reg [4*AWD-1:0] bank [0:2*WORDS-1];
reg [4*AWD-1:0] rd_reg, od_reg;

reg a_valid_reg, a_c0_reg, a_c1_reg, a_phase_reg;
reg a_scan_reg, a_p2_reg, a_p2last_reg, a_first_reg, a_last_reg;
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
    a_p2_reg <= lane_p2;
    a_p2last_reg <= lane_p2_last;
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

// read first: od_reg is the word before this write (at a fresh write: the previous
// period's final value of these two lags)
always @(posedge clk) begin
    if (a_valid_reg) begin
        bank[{a_phase_reg, a_q_reg}] <= new_w;
    end
    od_reg <= bank[{a_phase_reg, a_q_reg}];
end

// pass 1: the final update of each parity (m = N-1), the two lags l = 2q, 2q+1 of the word
// being written (parity 0 is final one half chip before parity 1); pass 2: the same lags
// of the previous period (od_reg) at the fresh writes
reg c_valid_reg, c_p2_reg, c_p2last_reg, c_first_reg, c_last_reg, c_phase_reg;
reg [QW-1:0] c_q_reg;
reg [NMAX-1:0] c_u_reg, c_v_reg;
reg [4*AWD-1:0] c_v_vals;   // {q1, i1, q0, i0}

always @(posedge clk) begin
    c_valid_reg <= a_valid_reg && (a_scan_reg || a_p2_reg);
    c_p2_reg <= a_p2_reg;
    c_p2last_reg <= a_p2last_reg;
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

wire [4*AWD-1:0] pin = c_p2_reg ? od_reg : c_v_vals;

/*
 * Stage C/D: squares, powers (2 lags per cycle); the pass-2 mask of the word
 */
reg [2*36-1:0] sq_reg;         // I^2 of the two lags
reg [2*AWD-1:0] qd_reg;        // Q of the two lags, one stage later
reg d_valid_reg, d_p2_reg, d_p2last_reg, d_first_reg, d_last_reg, d_phase_reg;
reg [QW-1:0] d_q_reg;
reg [NMAX-1:0] d_u_reg, d_v_reg;
reg [2*36-1:0] pw_reg;
reg e_valid_reg, e_p2_reg, e_p2last_reg, e_first_reg, e_last_reg, e_phase_reg;
reg e_mska_reg, e_mskb_reg;
reg e_nba_reg, e_nbb_reg, e_clr_reg;
reg [QW-1:0] e_q_reg;
reg [NMAX-1:0] e_u_reg, e_v_reg;

// excluded lags of the previous period (pass 2): l1 - 1, l1, l1 + 1 (circular modulo N) in
// the peak's parity; {l1 - 1, l1} (phi1 = 0) or {l1, l1 + 1} (phi1 = 1) in the other one:
// exactly the half-chip lags within +-2 of tau1 = 2 l1 + phi1 (circular modulo 2N)
reg [NMAX-1:0] zl_m_reg, zl_reg, zl_p_reg;
reg zph_reg;
wire z_same = (d_phase_reg == zph_reg);
wire z_en_m = z_same || !zph_reg;
wire z_en_p = z_same || zph_reg;
wire z_hit_m = z_en_m && (d_q_reg == zl_m_reg[NMAX-1:1]);
wire z_hit_c = (d_q_reg == zl_reg[NMAX-1:1]);
wire z_hit_p = z_en_p && (d_q_reg == zl_p_reg[NMAX-1:1]);
wire z_mska = (z_hit_m && !zl_m_reg[0]) || (z_hit_c && !zl_reg[0]) || (z_hit_p && !zl_p_reg[0]);
wire z_mskb = (z_hit_m && zl_m_reg[0]) || (z_hit_c && zl_reg[0]) || (z_hit_p && zl_p_reg[0]);
// the peak's neighbours tau1 -+ 1 are the masked lags of the other parity (l1 - 1 and l1
// for phi1 = 0, l1 and l1 + 1 for phi1 = 1), one in each lane of their word
wire z_other = d_valid_reg && d_p2_reg && !z_same;
wire z_nb_a = z_other && z_mska;
wire z_nb_b = z_other && z_mskb;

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
        sq_reg[36*k +: 36] <= $signed(pin[2*AWD*k +: AWD]) * $signed(pin[2*AWD*k +: AWD]);
        qd_reg[AWD*k +: AWD] <= pin[2*AWD*k+AWD +: AWD];
    end
    d_valid_reg <= c_valid_reg;
    d_p2_reg <= c_p2_reg;
    d_p2last_reg <= c_p2last_reg;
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
    e_p2_reg <= d_p2_reg;
    e_p2last_reg <= d_p2last_reg;
    e_first_reg <= d_first_reg;
    e_last_reg <= d_last_reg;
    e_phase_reg <= d_phase_reg;
    e_q_reg <= d_q_reg;
    e_u_reg <= d_u_reg;
    e_v_reg <= d_v_reg;
    e_mska_reg <= d_p2_reg && z_mska;
    e_mskb_reg <= d_p2_reg && z_mskb;
    e_nba_reg <= z_nb_a;
    e_nbb_reg <= z_nb_b;
    e_clr_reg <= d_valid_reg && d_p2_reg && d_first_reg && !d_phase_reg;
    if (rst) begin
        d_valid_reg <= 1'b0;
        e_valid_reg <= 1'b0;
    end
end

/*
 * Stage E: masked powers, the sum (pass 1); stage F: word maximum (first argmax of the
 * two lags)
 */
reg f_valid_reg, f_p2_reg, f_p2last_reg, f_first_reg, f_last_reg, f_phase_reg;
reg [QW-1:0] f_q_reg;
reg [NMAX-1:0] f_u_reg, f_v_reg;
reg [35:0] f_a_reg, f_b_reg;
reg [35:0] nb_even_reg, nb_odd_reg;
reg [SUMW-1:0] sum_reg;
reg g_valid_reg, g_p2_reg, g_p2last_reg, g_first_reg, g_last_reg, g_phase_reg, g_gi_reg;
reg [QW-1:0] g_q_reg;
reg [NMAX-1:0] g_u_reg, g_v_reg;
reg [35:0] g_gm_reg;

always @(posedge clk) begin
    f_valid_reg <= e_valid_reg;
    f_p2_reg <= e_p2_reg;
    f_p2last_reg <= e_p2last_reg;
    f_first_reg <= e_first_reg;
    f_last_reg <= e_last_reg;
    f_phase_reg <= e_phase_reg;
    f_q_reg <= e_q_reg;
    f_u_reg <= e_u_reg;
    f_v_reg <= e_v_reg;
    f_a_reg <= e_mska_reg ? 36'd0 : pw_reg[0 +: 36];
    // pass 2's first word clears them; a neighbour in lane a (even l) / b (odd l) loads
    if (e_clr_reg) begin
        nb_even_reg <= 36'd0;
        nb_odd_reg <= 36'd0;
    end
    if (e_nba_reg) begin
        nb_even_reg <= pw_reg[0 +: 36];
    end
    if (e_nbb_reg) begin
        nb_odd_reg <= pw_reg[36 +: 36];
    end
    f_b_reg <= e_mskb_reg ? 36'd0 : pw_reg[36 +: 36];
    if (e_valid_reg && !e_p2_reg) begin
        sum_reg <= ((e_first_reg && !e_phase_reg) ? {SUMW{1'b0}} : sum_reg) +
                   {{(SUMW-37){1'b0}}, {1'b0, pw_reg[0 +: 36]} + {1'b0, pw_reg[36 +: 36]}};
    end
    g_valid_reg <= f_valid_reg;
    g_p2_reg <= f_p2_reg;
    g_p2last_reg <= f_p2last_reg;
    g_first_reg <= f_first_reg;
    g_last_reg <= f_last_reg;
    g_phase_reg <= f_phase_reg;
    g_q_reg <= f_q_reg;
    g_u_reg <= f_u_reg;
    g_v_reg <= f_v_reg;
    g_gi_reg <= f_b_reg > f_a_reg;
    g_gm_reg <= (f_b_reg > f_a_reg) ? f_b_reg : f_a_reg;
    if (rst) begin
        f_valid_reg <= 1'b0;
        g_valid_reg <= 1'b0;
    end
end

/*
 * Stage G: pass 1, first argmax over tau = 2 l + phi (parity 0 is scanned first; a tie
 * goes to the smaller tau: compare {P, ~tau}) with the code state of its lag; pass 2, the
 * maximum of the masked powers
 */
reg [35:0] m1_reg, s_reg;
reg [NMAX:0] tau1_reg;
reg [NMAX-1:0] cap_u_reg, cap_v_reg;
reg done_reg, done2_reg, zone_reg;
reg scan_use_u_reg, scan_use_v_reg;
reg [3:0] scan_n_reg;
wire [NMAX-1:0] s_m1_reg = msk_scan[0*NMAX +: NMAX];
wire [NMAX-1:0] s_m2_reg = msk_scan[1*NMAX +: NMAX];
wire [NMAX-1:0] s_top_reg = msk_scan[2*NMAX +: NMAX];
// verilator lint_off UNUSEDSIGNAL
wire msk_unused = ^{msk_pend[0 +: NMAX], msk_pend[3*NMAX +: NMAX], msk_scan[3*NMAX +: NMAX]};
// verilator lint_on UNUSEDSIGNAL

wire [NMAX:0] g_tau = {g_q_reg, g_gi_reg, g_phase_reg};
wire p1_upd = (g_first_reg && !g_phase_reg) || ({g_gm_reg, ~g_tau} > {m1_reg, ~tau1_reg});

// N - 1 of the scanned period, and the peak's chip lag
wire [NMAX-1:0] n_m1 = ({{(NMAX-1){1'b0}}, 1'b1} << scan_n_reg) - {{(NMAX-2){1'b0}}, 2'd2};
wire [NMAX-1:0] l1 = tau1_reg[NMAX:1];

always @(posedge clk) begin
    done_reg <= 1'b0;
    done2_reg <= 1'b0;
    zone_reg <= 1'b0;
    if (f_valid_reg && !f_p2_reg && f_first_reg && !f_phase_reg) begin
        scan_use_u_reg <= cur_use_u_reg;
        scan_use_v_reg <= cur_use_v_reg;
        scan_n_reg <= cur_n_reg;
    end
    if (g_valid_reg && !g_p2_reg) begin
        if (p1_upd) begin
            m1_reg <= g_gm_reg;
            tau1_reg <= g_tau;
            // the electrode pass starts from chip index N - l1 (= -l1)
            if (g_gi_reg) begin
                cap_u_reg <= g_u_reg;
                cap_v_reg <= g_v_reg;
            end else begin
                cap_u_reg <= fwd(g_u_reg, c_m1_reg, c_top_reg);
                cap_v_reg <= fwd(g_v_reg, c_m2_reg, c_top_reg);
            end
        end
        if (g_last_reg && g_phase_reg) begin
            zone_reg <= 1'b1;
        end
    end
    if (zone_reg) begin
        done_reg <= 1'b1;
        zl_reg <= l1;
        zl_m_reg <= (l1 == 0) ? n_m1 : l1 - 1'b1;
        zl_p_reg <= (l1 == n_m1) ? {NMAX{1'b0}} : l1 + 1'b1;
        zph_reg <= tau1_reg[0];
    end
    if (g_valid_reg && g_p2_reg) begin
        if ((g_first_reg && !g_phase_reg) || (g_gm_reg > s_reg)) begin
            s_reg <= g_gm_reg;
        end
        if (g_p2last_reg) begin
            done2_reg <= 1'b1;
        end
    end
    if (rst) begin
        done_reg <= 1'b0;
        done2_reg <= 1'b0;
        zone_reg <= 1'b0;
    end
end

assign pk_done = done_reg;
assign pk_lag = tau1_reg;
assign pk_peak = m1_reg;
assign pk_sum = sum_reg;
assign pk2_done = done2_reg;
assign pk_second = s_reg;
assign pk_nb_even = nb_even_reg;
assign pk_nb_odd = nb_odd_reg;

/*
 * Electrode pass: 2 NCH accumulators (NCH/2 channels x I/Q per half word) on NCH adders;
 * each adder serves two of them through a ring of two registers: el_r1 <= el_r2 + x,
 * el_r2 <= el_r1, so the accumulator of the half being added is always in el_r2.  After
 * the 2N steps el_r2 holds half 0 (channels 0 .. NCH/2-1) and el_r1 half 1.
 */
localparam HL = NCH;       // accumulators per half
reg [NMAX-1:0] el_u_reg, el_v_reg;
reg [EW*HL-1:0] el_r1_reg, el_r2_reg;
wire el_code = (el_u_reg[0] & scan_use_u_reg) ^ (el_v_reg[0] & scan_use_v_reg);
// the windows of the peak's parity (the select folds into the adders' LUTs)
wire [WW*HL-1:0] el_x = tau1_reg[0] ? el_w1 : el_w0;

assign el_acc = {el_r1_reg, el_r2_reg};

// r2 + x * (code ? -1 : +1): a multiply by a 2-bit signed factor, so that the accumulator
// maps onto a DSP48E1 (multiplier, post-adder with r2 on the C port, P register = r1)
wire signed [1:0] el_sgn = el_code ? -2'sd1 : 2'sd1;
wire [EW*HL-1:0] el_sum;
genvar ge;
generate
    for (ge = 0; ge < HL; ge = ge + 1) begin : g_el
        assign el_sum[EW*ge +: EW] = $signed(el_r2_reg[EW*ge +: EW]) +
            $signed(el_x[WW*ge +: WW]) * el_sgn;
    end
endgenerate

always @(posedge clk) begin
    if (el_start) begin
        el_u_reg <= cap_u_reg;
        el_v_reg <= cap_v_reg;
        el_r1_reg <= 0;
        el_r2_reg <= 0;
    end else if (el_valid) begin
        for (k = 0; k < HL; k = k + 1) begin
            el_r1_reg[EW*k +: EW] <= el_sum[EW*k +: EW];
        end
        el_r2_reg <= el_r1_reg;
        // the code steps after both halves of each chip's window
        if (el_half) begin
            el_u_reg <= fwd(el_u_reg, s_m1_reg, s_top_reg);
            el_v_reg <= fwd(el_v_reg, s_m2_reg, s_top_reg);
        end
    end
end


endmodule

`resetall
