// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_iir_bank: band-pass bank of NBT bands x NSEC cascaded second-order
 * sections for NCH lanes, one time-shared multiply-accumulate per lane (all lanes
 * in lockstep share the sequencer and the coefficient read).
 *
 * Each section is a normal-form (coupled) state-space resonator:
 *   s1' = Q(alpha*s1 - beta*s2 + g1*x)      s2' = Q(beta*s1 + alpha*s2 + g2*x)
 *   y   = s1                                 (output = old state: one sample delay)
 * with poles r*exp(+-j*theta), alpha = r*cos(theta), beta = r*sin(theta), and Q the one
 * quantiser per state word (SW bits): acc / 2**CFRAC rounded half away from zero, but
 * truncated toward zero when |acc / 2**CFRAC| < T = 2**LCT_W, then the single clamp to
 * SW bits (sticky overflow). The state matrix is r times a rotation (normal), so
 * ||A s|| = r ||s||. For ||s|| > sqrt(2)/(1-r) the quantisation error (<= 1 per word)
 * cannot stop ||Q(A s)|| < ||s||; below that every word of A s is under T as long as
 * T >= sqrt(2)/(1-r) (checked by the coefficient designer), so it is truncated toward
 * zero and ||Q(A s)|| <= r ||s||. With zero input the state norm strictly decreases on
 * the integer lattice and reaches exactly zero (no zero-input limit cycles, tested),
 * while large signals see unbiased rounding (no truncation damping).
 * The band output is the old s1 of the last section rounded (half away from zero) to
 * DW bits (SW-DW fraction bits dropped) and clamped.
 * Section s of band b feeds section s+1 (x = old s1). States are double-buffered by
 * sample parity in a per-lane LUT-RAM, so there is no read-after-write hazard.
 *
 * Coefficients are signed CW-bit words with CFRAC fraction bits (Q2.16 by default):
 * address (b*NSEC + s)*4 + k, k = 0..3 -> alpha, beta, g1, g2. A shadow set is written
 * word by word; cfg_commit copies the whole shadow set into the active set at the next
 * idle cycle, i.e. between two decimated samples.
 *
 * Schedule per decimated sample: 1 cycle (write x), 6 MAC cycles per section (levels
 * outer, bands inner), 4 drain cycles: cycles = 1 + 6*NSEC*NBT + 4 (65 for NBT = 5,
 * NSEC = 2). in_ready is high only when idle with no commit pending (a commit is
 * copied, NBT*NSEC*4 cycles, before the next sample). Outputs: out_valid pulse per band (band
 * index, last-band flag, NCH outputs), per-lane overflow pulses.
 */
module psdrx_iir_bank #
(
    // number of lanes (channels)
    parameter NCH = 4,
    // number of bands (tone bands + noise-reference band)
    parameter NBT = 5,
    // sections per band (filter order = 2*NSEC)
    parameter NSEC = 2,
    // output width (signed)
    parameter DW = 18,
    // input and state width (signed)
    parameter SW = 25,
    // coefficient width (signed)
    parameter CW = 18,
    // coefficient fraction bits
    parameter CFRAC = 16,
    // log2 of the magnitude below which the state quantiser truncates toward zero
    parameter LCT_W = 12,
    // band index width
    parameter BW = 3,
    // coefficient address width
    parameter CA_W = 6
)
(
    input  wire                  clk,
    // configuration reset: coefficients, pending commit
    input  wire                  cfg_rst,
    // reset of the filter state and the sequencer (the state memory is cleared after it)
    input  wire                  rst,

    // coefficient shadow write port and commit
    input  wire                  cfg_coef_we,
    input  wire [CA_W-1:0]       cfg_coef_addr,
    input  wire [CW-1:0]         cfg_coef_data,
    input  wire                  cfg_commit,
    output wire                  coef_pending,
    output wire                  coef_addr_err,

    // decimated input sample (accepted when in_valid && in_ready)
    input  wire                  in_valid,
    input  wire [NCH*SW-1:0]     in_data,
    output wire                  in_ready,
    // a decimated sample is on its way (CIC comb pipeline busy): do not start a copy
    input  wire                  in_pending,

    // last-section outputs, one beat per band
    output wire                  out_valid,
    output wire [BW-1:0]         out_band,
    output wire                  out_last,
    output wire [NCH*DW-1:0]     out_data,
    output wire [NCH-1:0]        out_ovf
);

localparam NCOEF = NBT*NSEC*4;
localparam MD = 1 + NBT*NSEC*4;
localparam MA_W = $clog2(MD);
localparam ACC_W = CW + SW + 2;
localparam PW = CW + SW;
localparam LW = NSEC < 2 ? 1 : $clog2(NSEC);
localparam WAIT_CYC = 3;

initial begin
    if (NCH < 1 || NBT < 1 || NSEC < 1) begin
        $error("%m: NCH, NBT and NSEC must be >= 1");
        $finish;
    end
    if (SW < 4 || SW > 30 || CW < 4 || CW > 25 || DW < 2 || DW > SW) begin
        $error("%m: SW must be in 4..30, CW in 4..25, DW in 2..SW");
        $finish;
    end
    if (LCT_W < 1 || LCT_W > SW - 2) begin
        $error("%m: LCT_W must be in 1..SW-2");
        $finish;
    end
    if (CFRAC < 1 || CFRAC > CW - 2) begin
        $error("%m: CFRAC must be in 1..CW-2");
        $finish;
    end
    if ((1 << BW) < NBT) begin
        $error("%m: BW too small for NBT");
        $finish;
    end
    if ((1 << CA_W) < NCOEF) begin
        $error("%m: CA_W too small for NBT*NSEC*4 coefficients");
        $finish;
    end
end

// ---------------- coefficients ----------------
// shadow and active sets live in LUT-RAM; a commit copies the shadow set word by word
// into the active set (ST_COPY, NCOEF cycles) while the MAC pipeline is idle.
reg [CW-1:0]   shadow_mem [0:NCOEF-1];
reg [CW-1:0]   act_mem [0:NCOEF-1];
reg            commit_pending_reg;
reg            coef_addr_err_reg;
reg            coef_clr_reg;
reg [CA_W-1:0] copy_addr_reg;

localparam [2:0] ST_CLEAR = 3'd0, ST_IDLE = 3'd1, ST_RUN = 3'd2, ST_WAIT = 3'd3, ST_COPY = 3'd4;
reg [2:0] state_reg;

wire copy_start = state_reg == ST_IDLE && commit_pending_reg && !in_valid && !in_pending;
wire copy_last;

assign coef_pending = commit_pending_reg;
assign coef_addr_err = coef_addr_err_reg;

always @(posedge clk) begin
    if (cfg_coef_we && {{(32-CA_W){1'b0}}, cfg_coef_addr} < NCOEF) begin
        shadow_mem[cfg_coef_addr] <= cfg_coef_data;
    end
end

always @(posedge clk) begin
    if (state_reg == ST_COPY) begin
        act_mem[copy_addr_reg] <= shadow_mem[copy_addr_reg];
    end else if (state_reg == ST_CLEAR && coef_clr_reg && {{(32-MA_W){1'b0}}, clr_addr_reg} < NCOEF) begin
        act_mem[clr_addr_reg[CA_W-1:0]] <= {CW{1'b0}};
    end
end

reg recommit_reg;
assign copy_last = state_reg == ST_COPY && {{(32-CA_W){1'b0}}, copy_addr_reg} == NCOEF - 1;

always @(posedge clk) begin
    if (cfg_rst) begin
        commit_pending_reg <= 1'b0;
        recommit_reg <= 1'b0;
        coef_addr_err_reg <= 1'b0;
        coef_clr_reg <= 1'b1;
    end else begin
        if (!rst && state_reg == ST_CLEAR && {{(32-MA_W){1'b0}}, clr_addr_reg} == MD - 1) begin
            coef_clr_reg <= 1'b0;
        end
        coef_addr_err_reg <= cfg_coef_we && {{(32-CA_W){1'b0}}, cfg_coef_addr} >= NCOEF;
        // a commit stays pending until a copy has completed after it (rst
        // aborts a copy, which then restarts)
        if (copy_last && !rst) begin
            commit_pending_reg <= recommit_reg || cfg_commit;
            recommit_reg <= 1'b0;
        end else if (cfg_commit) begin
            commit_pending_reg <= 1'b1;
            if (state_reg == ST_COPY) begin
                recommit_reg <= 1'b1;
            end
        end
    end
end

// ---------------- sequencer ----------------
reg [LW-1:0]   lvl_reg;
reg [BW-1:0]   band_reg;
reg [2:0]      k_reg;
reg [2:0]      wait_reg;
reg            ph_reg;
reg [MA_W-1:0] clr_addr_reg;

// ready for the next decimated sample: idle and no coefficient copy about to start
assign in_ready = state_reg == ST_IDLE && !commit_pending_reg;
wire x_wr = in_valid && state_reg == ST_IDLE;

// address of state word comp (0: s1, 1: s2) of section (band, level) in parity slot
/* verilator lint_off UNUSEDSIGNAL */
function [MA_W-1:0] st_addr;
    input [31:0] band;
    input [31:0] level;
    input [31:0] comp;
    input [31:0] slot;
    reg [31:0] a;
    begin
        a = 1 + ((band*NSEC + level)*2 + comp)*2 + slot;
        st_addr = a[MA_W-1:0];
    end
endfunction
/* verilator lint_on UNUSEDSIGNAL */

wire [31:0] lvl_w = {{(32-LW){1'b0}}, lvl_reg};
wire [31:0] band_w = {{(32-BW){1'b0}}, band_reg};
wire [31:0] ph_w = {31'd0, ph_reg};
wire [31:0] nph_w = {31'd0, !ph_reg};
wire        lvl_is_last = lvl_w == NSEC - 1;

// operand of MAC step k: 0/3 -> s1, 1/4 -> s2, 2/5 -> section input
wire [MA_W-1:0] x_addr_c = (lvl_w == 0) ? {MA_W{1'b0}} : st_addr(band_w, lvl_w - 1, 0, ph_w);
wire [MA_W-1:0] rd_addr_c = (k_reg == 3'd0 || k_reg == 3'd3) ? st_addr(band_w, lvl_w, 0, ph_w) :
                            (k_reg == 3'd1 || k_reg == 3'd4) ? st_addr(band_w, lvl_w, 1, ph_w) :
                            x_addr_c;
// coefficient of step k: alpha, beta, g1, beta, alpha, g2
wire [1:0] cterm = (k_reg == 3'd0 || k_reg == 3'd4) ? 2'd0 :
                   (k_reg == 3'd1 || k_reg == 3'd3) ? 2'd1 :
                   (k_reg == 3'd2) ? 2'd2 : 2'd3;
/* verilator lint_off UNUSEDSIGNAL */
wire [31:0] cidx_c = (band_w*NSEC + lvl_w)*4 + {30'd0, cterm};
/* verilator lint_on UNUSEDSIGNAL */
wire [MA_W-1:0] wr_addr_c = st_addr(band_w, lvl_w, (k_reg >= 3'd3) ? 32'd1 : 32'd0, nph_w);

// issue stage
reg            i_valid_reg;
reg [MA_W-1:0] i_addr_reg;
reg [CA_W-1:0] i_cidx_reg;
reg            i_first_reg, i_last_reg, i_sub_reg, i_emit_reg;
reg [MA_W-1:0] i_waddr_reg;
reg [BW-1:0]   i_band_reg;

always @(posedge clk) begin
    if (rst) begin
        state_reg <= ST_CLEAR;
        clr_addr_reg <= {MA_W{1'b0}};
        copy_addr_reg <= {CA_W{1'b0}};
        lvl_reg <= {LW{1'b0}};
        band_reg <= {BW{1'b0}};
        k_reg <= 3'd0;
        wait_reg <= 3'd0;
        ph_reg <= 1'b0;
        i_valid_reg <= 1'b0;
    end else begin
        i_valid_reg <= 1'b0;
        case (state_reg)
            ST_CLEAR: begin
                clr_addr_reg <= clr_addr_reg + 1'b1;
                if ({{(32-MA_W){1'b0}}, clr_addr_reg} == MD - 1) begin
                    state_reg <= ST_IDLE;
                end
            end
            ST_COPY: begin
                copy_addr_reg <= copy_addr_reg + 1'b1;
                if ({{(32-CA_W){1'b0}}, copy_addr_reg} == NCOEF - 1) begin
                    copy_addr_reg <= {CA_W{1'b0}};
                    state_reg <= ST_IDLE;
                end
            end
            ST_IDLE: begin
                if (copy_start) begin
                    state_reg <= ST_COPY;
                end else if (in_valid) begin
                    state_reg <= ST_RUN;
                    lvl_reg <= {LW{1'b0}};
                    band_reg <= {BW{1'b0}};
                    k_reg <= 3'd0;
                end
            end
            ST_RUN: begin
                i_valid_reg <= 1'b1;
                if (k_reg == 3'd5) begin
                    k_reg <= 3'd0;
                    if (band_w == NBT - 1) begin
                        band_reg <= {BW{1'b0}};
                        if (lvl_is_last) begin
                            wait_reg <= WAIT_CYC;
                            state_reg <= ST_WAIT;
                        end else begin
                            lvl_reg <= lvl_reg + 1'b1;
                        end
                    end else begin
                        band_reg <= band_reg + 1'b1;
                    end
                end else begin
                    k_reg <= k_reg + 1'b1;
                end
            end
            ST_WAIT: begin // let the last writes land before the next sample
                if (wait_reg == 3'd0) begin
                    state_reg <= ST_IDLE;
                    lvl_reg <= {LW{1'b0}};
                    ph_reg <= !ph_reg;
                end else begin
                    wait_reg <= wait_reg - 1'b1;
                end
            end
            default: begin
                state_reg <= ST_IDLE;
            end
        endcase
    end
end

always @(posedge clk) begin
    i_addr_reg <= rd_addr_c;
    i_cidx_reg <= cidx_c[CA_W-1:0];
    i_first_reg <= k_reg == 3'd0 || k_reg == 3'd3;
    i_last_reg <= k_reg == 3'd2 || k_reg == 3'd5;
    i_sub_reg <= k_reg == 3'd1;
    i_emit_reg <= lvl_is_last && k_reg == 3'd0;
    i_waddr_reg <= wr_addr_c;
    i_band_reg <= band_reg;
end

// ---------------- MAC pipeline (shared control) ----------------
reg            s1_valid_reg, s1_first_reg, s1_last_reg, s1_sub_reg, s1_emit_reg;
reg [MA_W-1:0] s1_waddr_reg;
reg [BW-1:0]   s1_band_reg;
reg [CW-1:0]   s1_coef_reg;
reg            s2_valid_reg, s2_first_reg, s2_last_reg, s2_sub_reg;
reg [MA_W-1:0] s2_waddr_reg;
reg            s3_valid_reg;
reg [MA_W-1:0] s3_waddr_reg;
reg            out_valid_reg, out_last_reg;
reg [BW-1:0]   out_band_reg;

always @(posedge clk) begin
    if (rst) begin
        s1_valid_reg <= 1'b0;
        s2_valid_reg <= 1'b0;
        s3_valid_reg <= 1'b0;
        out_valid_reg <= 1'b0;
    end else begin
        s1_valid_reg <= i_valid_reg;
        s2_valid_reg <= s1_valid_reg;
        s3_valid_reg <= s2_valid_reg && s2_last_reg;
        out_valid_reg <= s1_valid_reg && s1_emit_reg;
    end
    s1_coef_reg <= act_mem[i_cidx_reg];
    s1_first_reg <= i_first_reg;
    s1_last_reg <= i_last_reg;
    s1_sub_reg <= i_sub_reg;
    s1_emit_reg <= i_emit_reg;
    s1_waddr_reg <= i_waddr_reg;
    s1_band_reg <= i_band_reg;
    s2_first_reg <= s1_first_reg;
    s2_last_reg <= s1_last_reg;
    s2_sub_reg <= s1_sub_reg;
    s2_waddr_reg <= s1_waddr_reg;
    s3_waddr_reg <= s2_waddr_reg;
    out_last_reg <= {{(32-BW){1'b0}}, s1_band_reg} == NBT - 1;
    out_band_reg <= s1_band_reg;
end

assign out_valid = out_valid_reg;
assign out_band = out_band_reg;
assign out_last = out_last_reg;

// one write port per lane memory: clear, new input, or new state word
wire            wr_clear = state_reg == ST_CLEAR;
wire            wr_st = s3_valid_reg;
wire [MA_W-1:0] wr_addr = wr_clear ? clr_addr_reg : (x_wr ? {MA_W{1'b0}} : s3_waddr_reg);

genvar ch;
generate
    for (ch = 0; ch < NCH; ch = ch + 1) begin : g_lane
        reg  [SW-1:0]    st_mem [0:MD-1];
        reg  [SW-1:0]    s1_data_reg;
        reg  [PW-1:0]    s2_prod_reg;
        reg  [ACC_W-1:0] s3_acc_reg;
        reg  [DW-1:0]    y_reg;
        reg              ovf_reg;
        wire [SW-1:0]    q;
        wire             q_sat;
        wire [DW-1:0]    y_round;
        wire [ACC_W-1:0] prod_ext = {{(ACC_W-PW){s2_prod_reg[PW-1]}}, s2_prod_reg};
        wire [ACC_W-1:0] acc_base = s2_first_reg ? {ACC_W{1'b0}} : s3_acc_reg;
        wire [SW-1:0]    wr_data = wr_clear ? {SW{1'b0}} : (x_wr ? in_data[ch*SW +: SW] : q);

        always @(posedge clk) begin
            if (wr_clear || x_wr || wr_st) begin
                st_mem[wr_addr] <= wr_data;
            end
        end

        always @(posedge clk) begin
            s1_data_reg <= st_mem[i_addr_reg];
            s2_prod_reg <= $signed(s1_coef_reg) * $signed(s1_data_reg);
            if (s2_valid_reg) begin
                s3_acc_reg <= s2_sub_reg ? acc_base - prod_ext : acc_base + prod_ext;
            end
        end

        psdrx_sat_shift #(
            .IN_W(ACC_W), .OUT_W(SW), .SHIFT(CFRAC), .ROUND(3), .TZ_BELOW(LCT_W)
        ) quant_inst (
            .in(s3_acc_reg), .out(q), .sat(q_sat)
        );

        // band output: old s1 of the last section, SW-DW fraction bits rounded off
        /* verilator lint_off UNUSEDSIGNAL */
        wire y_round_sat;
        /* verilator lint_on UNUSEDSIGNAL */
        psdrx_sat_shift #(
            .IN_W(SW), .OUT_W(DW), .SHIFT(SW-DW), .ROUND(3)
        ) out_round_inst (
            .in(s1_data_reg), .out(y_round), .sat(y_round_sat)
        );

        always @(posedge clk) begin
            if (rst) begin
                ovf_reg <= 1'b0;
                y_reg <= {DW{1'b0}};
            end else begin
                ovf_reg <= wr_st && q_sat;
                if (s1_valid_reg && s1_emit_reg) begin
                    y_reg <= y_round;
                end
            end
        end

        assign out_data[ch*DW +: DW] = y_reg;
        assign out_ovf[ch] = ovf_reg;
    end
endgenerate

endmodule

`resetall
