// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_gold_frontend: shared front end of the Gold-code path.
 *
 * Per channel: clamp to 12 bit, subtract the mean of the previous 2^DC_LOG2-sample block,
 * mix with a parabolic sine/cosine table of period 2*SPH samples (one 50 kHz carrier
 * period), integrate-and-dump over SPH samples (half a chip) and scale:
 *   h = sat16((sum x_dc*LO) >>> FE_SHIFT)
 * and forms the full-carrier-period window of the half chip and the one before,
 *   w[g] = h[g-1] + h[g]   (17 bit; h[-1] = 0 after reset)
 * The channels of a beat are processed one per cycle (one I and one Q multiplier, one
 * integrator adder and one window adder each; the per-channel state rotates through
 * register chains), so beats are accepted at most every NCH cycles (s_axis_tready
 * back-pressure).
 * Output: one window word per half chip {ch[NCH-1].Q, ch[NCH-1].I, ..., ch[0].Q, ch[0].I},
 * its channel sums, and the half chip's flags (bit 0: an input lane was outside 12 bit,
 * bit 1: h saturated).
 * Model: sim/psdrx/hw/gold.py front_end(), windows().
 */
module psdrx_gold_frontend #
(
    // number of ADC channels
    parameter NCH = 4,
    // ADC samples per half chip (even, >= 4); LO period is 2*SPH
    parameter SPH = 100,
    // DC estimate block length 2^DC_LOG2 samples
    parameter DC_LOG2 = 14,
    // right shift of the half-chip integrator
    parameter FE_SHIFT = 9,
    // half-chip word width
    parameter HW = 16
)
(
    input  wire                   clk,
    input  wire                   rst,

    /*
     * ADC sample stream (16-bit lanes, sign-extended 12-bit samples); one beat is taken
     * at most every NCH cycles
     */
    input  wire [16*NCH-1:0]      s_axis_tdata,
    input  wire                   s_axis_tvalid,
    output wire                   s_axis_tready,
    output wire                   s_axis_hc_last,   // the beat offered now ends a half chip

    /*
     * Window I/Q words (HW + 1 bits per channel and component), one per half chip
     */
    output wire [2*(HW+1)*NCH-1:0] m_w_data,
    output wire [2*(HW+4)-1:0]    m_w_sum,      // {Q, I} sums of w over the channels
    output wire [1:0]             m_w_flags,
    output wire                   m_w_valid,
    input  wire                   m_w_ready
);

localparam LO_W = 8;
localparam WW = HW + 1;                         // window width
localparam WSW = WW + 3;                        // channel sum of w (NCH <= 8)
localparam LO_AMP = 127;
localparam PW = 13 + LO_W;                      // product width
localparam AW = PW + $clog2(SPH) + 1;           // integrator width
localparam PH_W = $clog2(2*SPH);
localparam DCA_W = 12 + DC_LOG2 + 1;
localparam CW = (NCH > 1) ? $clog2(NCH) : 1;
localparam [PH_W-1:0] PH_MID = SPH - 1;
localparam [PH_W-1:0] PH_LAST = 2*SPH - 1;
localparam [PH_W-1:0] PH_QUART = SPH / 2;
localparam [PH_W-1:0] PH_WRAP = 2*SPH - SPH/2;
localparam integer CHL = NCH - 1;
localparam [CW-1:0] CH_LAST = CHL[CW-1:0];

initial begin
    if (NCH < 1 || NCH > 8) begin
        $error("%m: NCH must be in [1, 8]");
        $finish;
    end
    if (SPH < 4 || (SPH % 2) != 0) begin
        $error("%m: SPH must be even and >= 4");
        $finish;
    end
    if (DC_LOG2 < 1 || DC_LOG2 > 20) begin
        $error("%m: DC_LOG2 must be in [1, 20]");
        $finish;
    end
    if (FE_SHIFT < 0 || FE_SHIFT >= AW) begin
        $error("%m: FE_SHIFT out of range");
        $finish;
    end
    if (HW < 4 || HW > 24) begin
        $error("%m: HW must be in [4, 24]");
        $finish;
    end
end

// LO table: parabola on each half period, T[p] = (4 A p (SPH-p) + SPH^2/2) / SPH^2
function integer lo_val(input integer p);
    integer q;
    begin
        q = (p < SPH) ? p : p - SPH;
        lo_val = (4 * LO_AMP * q * (SPH - q) + (SPH * SPH) / 2) / (SPH * SPH);
        if (p >= SPH) lo_val = -lo_val;
    end
endfunction

reg [LO_W-1:0] lo_rom [0:2*SPH-1];
integer ii;
// verilator lint_off UNUSEDSIGNAL
integer lo_tmp;
// verilator lint_on UNUSEDSIGNAL
initial begin
    for (ii = 0; ii < 2*SPH; ii = ii + 1) begin
        lo_tmp = lo_val(ii);
        lo_rom[ii] = lo_tmp[LO_W-1:0];
    end
end

/*
 * Beat capture: the beat, its LO values and its flags; then one channel per cycle
 */
reg [PH_W-1:0] phase_reg;
reg [DC_LOG2-1:0] dc_cnt_reg;
reg [16*NCH-1:0] beat_reg;
reg [LO_W-1:0] b_cos_reg, b_sin_reg;
reg b_last_reg, b_dcend_reg;
reg busy_reg;
reg [CW-1:0] ch_reg;

reg out_valid_reg;
reg [2*HW*NCH-1:0] out_data_reg;    // h of the last half chip (rotating while it is dumped)
reg [2*WW*NCH-1:0] out_w_reg;
reg [WSW-1:0] out_sum_i_reg, out_sum_q_reg;
reg [1:0] out_flags_reg;

wire step = busy_reg;
wire step_last = busy_reg && (ch_reg == CH_LAST);
// accept only while no half-chip word is waiting (the pipeline holds < SPH samples)
assign s_axis_tready = !out_valid_reg && (!busy_reg || step_last);
wire accept = s_axis_tvalid && s_axis_tready;
wire hc_last = (phase_reg == PH_MID) || (phase_reg == PH_LAST);
assign s_axis_hc_last = hc_last;

assign m_w_data = out_w_reg;
assign m_w_sum = {out_sum_q_reg, out_sum_i_reg};
assign m_w_flags = out_flags_reg;
assign m_w_valid = out_valid_reg;

wire [PH_W-1:0] phase_cos = (phase_reg >= PH_WRAP) ? phase_reg - PH_WRAP : phase_reg + PH_QUART;

always @(posedge clk) begin
    if (accept) begin
        beat_reg <= s_axis_tdata;
        phase_reg <= (phase_reg == PH_LAST) ? {PH_W{1'b0}} : phase_reg + 1'b1;
        b_last_reg <= hc_last;
        b_dcend_reg <= &dc_cnt_reg;
        b_cos_reg <= lo_rom[phase_cos];
        b_sin_reg <= lo_rom[phase_reg];
        dc_cnt_reg <= dc_cnt_reg + 1'b1;
        busy_reg <= 1'b1;
        ch_reg <= 0;
    end else if (step_last) begin
        busy_reg <= 1'b0;
    end
    if (step && !step_last) begin
        ch_reg <= ch_reg + 1'b1;
    end
    if (rst) begin
        phase_reg <= 0;
        dc_cnt_reg <= 0;
        busy_reg <= 1'b0;
        ch_reg <= 0;
    end
end

/*
 * Stage 0 (one channel per cycle): clamp, DC removal with the rotating DC state
 * (index 0 of the chains is the channel being processed)
 */
wire [15:0] lane = beat_reg[16*ch_reg +: 16];
wire lane_hi = $signed(lane) > 16'sd2047;
wire lane_lo = $signed(lane) < -16'sd2048;
wire [11:0] x_clamp = lane_hi ? 12'h7ff : lane_lo ? 12'h800 : lane[11:0];

reg [NCH*DCA_W-1:0] dc_acc_reg;
reg [NCH*12-1:0] dc_mean_reg;
wire [DCA_W-1:0] dc_acc_next = dc_acc_reg[0 +: DCA_W] +
    {{(DCA_W-12){x_clamp[11]}}, x_clamp};

reg s0_valid_reg, s0_last_reg, s0_bad_reg, s0_chl_reg, s0_chf_reg;
reg [12:0] s0_x_reg;
reg [LO_W-1:0] s0_cos_reg, s0_sin_reg;

always @(posedge clk) begin
    s0_valid_reg <= step;
    if (step) begin
        s0_x_reg <= {x_clamp[11], x_clamp} - {dc_mean_reg[11], dc_mean_reg[11:0]};
        s0_bad_reg <= lane_hi || lane_lo;
        s0_last_reg <= b_last_reg;
        s0_chl_reg <= (ch_reg == CH_LAST);
        s0_chf_reg <= (ch_reg == 0);
        s0_cos_reg <= b_cos_reg;
        s0_sin_reg <= b_sin_reg;
        // rotate: the processed channel's state goes to the end of the chain
        if (NCH > 1) begin
            dc_acc_reg[0 +: (NCH-1)*DCA_W] <= dc_acc_reg[DCA_W +: (NCH-1)*DCA_W];
            dc_mean_reg[0 +: (NCH-1)*12] <= dc_mean_reg[12 +: (NCH-1)*12];
        end
        dc_acc_reg[(NCH-1)*DCA_W +: DCA_W] <= b_dcend_reg ? {DCA_W{1'b0}} : dc_acc_next;
        dc_mean_reg[(NCH-1)*12 +: 12] <= b_dcend_reg ? dc_acc_next[DC_LOG2 +: 12] :
                                                      dc_mean_reg[0 +: 12];
    end
    if (rst) begin
        s0_valid_reg <= 1'b0;
        dc_acc_reg <= 0;
        dc_mean_reg <= 0;
    end
end

/*
 * Stage 1: products (one I and one Q multiplier)
 */
reg s1_valid_reg, s1_last_reg, s1_bad_reg, s1_chl_reg, s1_chf_reg;
reg [PW-1:0] s1_pi_reg, s1_pq_reg;

always @(posedge clk) begin
    s1_valid_reg <= s0_valid_reg;
    s1_last_reg <= s0_last_reg;
    s1_bad_reg <= s0_bad_reg;
    s1_chl_reg <= s0_chl_reg;
    s1_chf_reg <= s0_chf_reg;
    s1_pi_reg <= $signed(s0_x_reg) * $signed(s0_cos_reg);
    s1_pq_reg <= $signed(s0_x_reg) * $signed(s0_sin_reg);
    if (rst) begin
        s1_valid_reg <= 1'b0;
    end
end

/*
 * Stage 2: integrate and dump (rotating integrator chains, output shift register)
 */
reg [NCH*AW-1:0] acc_i_reg, acc_q_reg;
reg bad_acc_reg, sat_acc_reg;

wire [AW-1:0] acc_i_sum = acc_i_reg[0 +: AW] + {{(AW-PW){s1_pi_reg[PW-1]}}, s1_pi_reg};
wire [AW-1:0] acc_q_sum = acc_q_reg[0 +: AW] + {{(AW-PW){s1_pq_reg[PW-1]}}, s1_pq_reg};
wire [HW-1:0] h_i, h_q;
wire h_sat_i, h_sat_q;

psdrx_sat_shift #(.IN_W(AW), .OUT_W(HW), .SHIFT(FE_SHIFT), .ROUND(0)) sat_i (
    .in(acc_i_sum), .out(h_i), .sat(h_sat_i)
);
psdrx_sat_shift #(.IN_W(AW), .OUT_W(HW), .SHIFT(FE_SHIFT), .ROUND(0)) sat_q (
    .in(acc_q_sum), .out(h_q), .sat(h_sat_q)
);

wire bad_now = bad_acc_reg || s1_bad_reg;
wire sat_now = sat_acc_reg || h_sat_i || h_sat_q;

// the dumped h of a channel and the same channel's h of the half chip before (it leaves the
// bottom of out_data_reg as the new one enters at the top)
reg wv_reg, wf_reg, wl_reg;
reg [2*HW-1:0] wn_reg, wo_reg;

always @(posedge clk) begin
    wv_reg <= 1'b0;
    if (s1_valid_reg) begin
        if (NCH > 1) begin
            acc_i_reg[0 +: (NCH-1)*AW] <= acc_i_reg[AW +: (NCH-1)*AW];
            acc_q_reg[0 +: (NCH-1)*AW] <= acc_q_reg[AW +: (NCH-1)*AW];
        end
        acc_i_reg[(NCH-1)*AW +: AW] <= s1_last_reg ? {AW{1'b0}} : acc_i_sum;
        acc_q_reg[(NCH-1)*AW +: AW] <= s1_last_reg ? {AW{1'b0}} : acc_q_sum;
        if (s1_last_reg) begin
            // channel c enters at the top and reaches slot c after the last channel
            if (NCH > 1) begin
                out_data_reg[0 +: 2*HW*(NCH-1)] <= out_data_reg[2*HW +: 2*HW*(NCH-1)];
            end
            out_data_reg[2*HW*(NCH-1) +: 2*HW] <= {h_q, h_i};
            wv_reg <= 1'b1;
            wf_reg <= s1_chf_reg;
            wl_reg <= s1_chl_reg;
            wn_reg <= {h_q, h_i};
            wo_reg <= out_data_reg[0 +: 2*HW];
        end
        if (s1_chl_reg) begin
            bad_acc_reg <= s1_last_reg ? 1'b0 : bad_now;
            sat_acc_reg <= 1'b0;
            if (s1_last_reg) begin
                out_flags_reg <= {sat_now, bad_now};
            end
        end else begin
            bad_acc_reg <= bad_now;
            sat_acc_reg <= s1_last_reg && sat_now;
        end
    end
    if (rst) begin
        acc_i_reg <= 0;
        acc_q_reg <= 0;
        bad_acc_reg <= 1'b0;
        sat_acc_reg <= 1'b0;
        out_data_reg <= 0;
        wv_reg <= 1'b0;
    end
end

/*
 * Stage 3: window w = h + h_before, channel sums; the word is complete after the last
 * channel
 */
wire [WW-1:0] w_i = {wn_reg[HW-1], wn_reg[0 +: HW]} + {wo_reg[HW-1], wo_reg[0 +: HW]};
wire [WW-1:0] w_q = {wn_reg[2*HW-1], wn_reg[HW +: HW]} + {wo_reg[2*HW-1], wo_reg[HW +: HW]};

always @(posedge clk) begin
    if (m_w_ready) begin
        out_valid_reg <= 1'b0;
    end
    if (wv_reg) begin
        if (NCH > 1) begin
            out_w_reg[0 +: 2*WW*(NCH-1)] <= out_w_reg[2*WW +: 2*WW*(NCH-1)];
        end
        out_w_reg[2*WW*(NCH-1) +: 2*WW] <= {w_q, w_i};
        out_sum_i_reg <= (wf_reg ? {WSW{1'b0}} : out_sum_i_reg) + {{(WSW-WW){w_i[WW-1]}}, w_i};
        out_sum_q_reg <= (wf_reg ? {WSW{1'b0}} : out_sum_q_reg) + {{(WSW-WW){w_q[WW-1]}}, w_q};
        if (wl_reg) begin
            out_valid_reg <= 1'b1;
        end
    end
    if (rst) begin
        out_valid_reg <= 1'b0;
    end
end

endmodule

`resetall
