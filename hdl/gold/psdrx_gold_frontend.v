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
 * Output: one word per half chip {ch[NCH-1].Q, ch[NCH-1].I, ..., ch[0].Q, ch[0].I}, with
 * the half chip's flags (bit 0: an input lane was outside 12 bit, bit 1: h saturated).
 * Model: sim/psdrx/hw/gold.py front_end().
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
     * ADC sample stream (16-bit lanes, sign-extended 12-bit samples)
     */
    input  wire [16*NCH-1:0]      s_axis_tdata,
    input  wire                   s_axis_tvalid,
    output wire                   s_axis_tready,

    /*
     * Half-chip I/Q words
     */
    output wire [2*HW*NCH-1:0]    m_h_data,
    output wire [1:0]             m_h_flags,
    output wire                   m_h_valid,
    input  wire                   m_h_ready
);

localparam LO_W = 8;
localparam LO_AMP = 127;
localparam PW = 13 + LO_W;                      // product width
localparam AW = PW + $clog2(SPH) + 1;           // integrator width
localparam PH_W = $clog2(2*SPH);
localparam DCA_W = 12 + DC_LOG2 + 1;
localparam [PH_W-1:0] PH_MID = SPH - 1;
localparam [PH_W-1:0] PH_LAST = 2*SPH - 1;
localparam [PH_W-1:0] PH_QUART = SPH / 2;
localparam [PH_W-1:0] PH_WRAP = 2*SPH - SPH/2;

initial begin
    if (NCH < 1) begin
        $error("psdrx_gold_frontend: NCH must be >= 1");
        $finish;
    end
    if (SPH < 4 || (SPH % 2) != 0) begin
        $error("psdrx_gold_frontend: SPH must be even and >= 4");
        $finish;
    end
    if (DC_LOG2 < 1 || DC_LOG2 > 20) begin
        $error("psdrx_gold_frontend: DC_LOG2 must be in [1, 20]");
        $finish;
    end
    if (FE_SHIFT < 0 || FE_SHIFT >= AW) begin
        $error("psdrx_gold_frontend: FE_SHIFT out of range");
        $finish;
    end
    if (HW < 4 || HW > 24) begin
        $error("psdrx_gold_frontend: HW must be in [4, 24]");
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

// stage 0: accept, clamp, DC removal, LO lookup
reg [PH_W-1:0] phase_reg;
reg [DC_LOG2-1:0] dc_cnt_reg;
reg [NCH*DCA_W-1:0] dc_acc_reg;
reg [NCH*12-1:0] dc_mean_reg;

reg s0_valid_reg, s0_last_reg, s0_bad_reg;
reg [NCH*13-1:0] s0_x_reg;
reg [LO_W-1:0] s0_cos_reg, s0_sin_reg;

reg s1_valid_reg, s1_last_reg, s1_bad_reg;
reg [NCH*PW-1:0] s1_pi_reg, s1_pq_reg;

reg [NCH*AW-1:0] acc_i_reg, acc_q_reg;
reg bad_acc_reg;

reg [2*HW*NCH-1:0] out_data_reg;
reg [1:0] out_flags_reg;
reg out_valid_reg;

// accept only while no half-chip word is waiting (the pipeline holds < SPH samples)
assign s_axis_tready = !out_valid_reg;
wire accept = s_axis_tvalid && s_axis_tready;

assign m_h_data = out_data_reg;
assign m_h_flags = out_flags_reg;
assign m_h_valid = out_valid_reg;

wire [PH_W-1:0] phase_cos = (phase_reg >= PH_WRAP) ? phase_reg - PH_WRAP : phase_reg + PH_QUART;

// per-channel combinational helpers
reg [NCH*12-1:0] x_clamp;
reg [NCH-1:0] x_bad;
reg [NCH*DCA_W-1:0] dc_acc_next;
integer c;
always @* begin
    for (c = 0; c < NCH; c = c + 1) begin
        if ($signed(s_axis_tdata[16*c +: 16]) > 16'sd2047) begin
            x_clamp[12*c +: 12] = 12'h7ff;
            x_bad[c] = 1'b1;
        end else if ($signed(s_axis_tdata[16*c +: 16]) < -16'sd2048) begin
            x_clamp[12*c +: 12] = 12'h800;
            x_bad[c] = 1'b1;
        end else begin
            x_clamp[12*c +: 12] = s_axis_tdata[16*c +: 12];
            x_bad[c] = 1'b0;
        end
        dc_acc_next[DCA_W*c +: DCA_W] = dc_acc_reg[DCA_W*c +: DCA_W] +
            {{(DCA_W-12){x_clamp[12*c+11]}}, x_clamp[12*c +: 12]};
    end
end

always @(posedge clk) begin
    s0_valid_reg <= accept;
    if (accept) begin
        phase_reg <= (phase_reg == PH_LAST) ? {PH_W{1'b0}} : phase_reg + 1'b1;
        s0_last_reg <= (phase_reg == PH_MID) || (phase_reg == PH_LAST);
        s0_bad_reg <= |x_bad;
        s0_cos_reg <= lo_rom[phase_cos];
        s0_sin_reg <= lo_rom[phase_reg];
        for (c = 0; c < NCH; c = c + 1) begin
            s0_x_reg[13*c +: 13] <= {x_clamp[12*c+11], x_clamp[12*c +: 12]} -
                                    {dc_mean_reg[12*c+11], dc_mean_reg[12*c +: 12]};
        end
        dc_cnt_reg <= dc_cnt_reg + 1'b1;
        if (&dc_cnt_reg) begin
            for (c = 0; c < NCH; c = c + 1) begin
                dc_mean_reg[12*c +: 12] <= dc_acc_next[DCA_W*c + DC_LOG2 +: 12];
            end
            dc_acc_reg <= 0;
        end else begin
            dc_acc_reg <= dc_acc_next;
        end
    end

    // stage 1: products
    s1_valid_reg <= s0_valid_reg;
    s1_last_reg <= s0_last_reg;
    s1_bad_reg <= s0_bad_reg;
    for (c = 0; c < NCH; c = c + 1) begin
        s1_pi_reg[PW*c +: PW] <= $signed(s0_x_reg[13*c +: 13]) * $signed(s0_cos_reg);
        s1_pq_reg[PW*c +: PW] <= $signed(s0_x_reg[13*c +: 13]) * $signed(s0_sin_reg);
    end

    // stage 2: integrate and dump
    if (m_h_ready) begin
        out_valid_reg <= 1'b0;
    end
    if (s1_valid_reg) begin
        if (s1_last_reg) begin
            acc_i_reg <= 0;
            acc_q_reg <= 0;
            bad_acc_reg <= 1'b0;
            out_data_reg <= h_next;
            out_flags_reg <= {|h_sat, bad_acc_reg | s1_bad_reg};
            out_valid_reg <= 1'b1;
        end else begin
            acc_i_reg <= acc_i_sum;
            acc_q_reg <= acc_q_sum;
            bad_acc_reg <= bad_acc_reg | s1_bad_reg;
        end
    end

    if (rst) begin
        phase_reg <= 0;
        dc_cnt_reg <= 0;
        dc_acc_reg <= 0;
        dc_mean_reg <= 0;
        s0_valid_reg <= 1'b0;
        s1_valid_reg <= 1'b0;
        acc_i_reg <= 0;
        acc_q_reg <= 0;
        bad_acc_reg <= 1'b0;
        out_valid_reg <= 1'b0;
    end
end

// integrator sums and output scaling
wire [NCH*AW-1:0] acc_i_sum, acc_q_sum;
wire [2*HW*NCH-1:0] h_next;
wire [2*NCH-1:0] h_sat;

genvar g;
generate
    for (g = 0; g < NCH; g = g + 1) begin : g_ch
        assign acc_i_sum[AW*g +: AW] = acc_i_reg[AW*g +: AW] +
            {{(AW-PW){s1_pi_reg[PW*g+PW-1]}}, s1_pi_reg[PW*g +: PW]};
        assign acc_q_sum[AW*g +: AW] = acc_q_reg[AW*g +: AW] +
            {{(AW-PW){s1_pq_reg[PW*g+PW-1]}}, s1_pq_reg[PW*g +: PW]};

        psdrx_sat_shift #(.IN_W(AW), .OUT_W(HW), .SHIFT(FE_SHIFT), .ROUND(0)) sat_i (
            .in(acc_i_sum[AW*g +: AW]),
            .out(h_next[2*HW*g +: HW]),
            .sat(h_sat[2*g])
        );
        psdrx_sat_shift #(.IN_W(AW), .OUT_W(HW), .SHIFT(FE_SHIFT), .ROUND(0)) sat_q (
            .in(acc_q_sum[AW*g +: AW]),
            .out(h_next[2*HW*g+HW +: HW]),
            .sat(h_sat[2*g+1])
        );
    end
endgenerate

endmodule

`resetall
