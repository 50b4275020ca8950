// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_cic_decim: CIC decimator (Hogenauer, differential delay 1) for NCH
 * lanes in lockstep, decimation DECIM, order ORDER.
 *
 * Integrators run on every accepted input beat (registered chain: stage k adds
 * the previous value of stage k-1), modulo 2**ACC_W, which is exact because
 * ACC_W >= IN_W + ORDER*log2(DECIM). After every DECIM-th beat the last
 * integrator enters ORDER registered comb stages, then psdrx_sat_shift
 * (floor, >> SHIFT) scales to OUT_W bits with saturation (out_sat pulse).
 * Gain DECIM**ORDER / 2**SHIFT (SHIFT leaves one bit of headroom).
 * Latency: last beat of a period -> out_valid after ORDER + 2 cycles.
 */
module psdrx_cic_decim #
(
    // number of lanes (channels)
    parameter NCH = 4,
    // input sample width (signed)
    parameter IN_W = 12,
    // CIC order (number of integrator / comb pairs)
    parameter ORDER = 3,
    // decimation ratio
    parameter DECIM = 25,
    // output width (signed)
    parameter OUT_W = 18
)
(
    input  wire                  clk,
    input  wire                  rst,

    // input beats (one per ADC sample instant)
    input  wire                  in_valid,
    input  wire [NCH*IN_W-1:0]   in_data,
    // the next accepted beat completes a decimation period
    output wire                  in_period_last,
    // a decimated sample is travelling through the comb pipeline
    output wire                  busy,

    // decimated output (one-cycle pulse)
    output wire                  out_valid,
    output wire [NCH*OUT_W-1:0]  out_data,
    output wire [NCH-1:0]        out_sat
);

localparam LOG_R = $clog2(DECIM);
localparam ACC_W = IN_W + ORDER*LOG_R + 1;
localparam GAIN_LOG = $clog2(DECIM**ORDER);
localparam SHIFT_RAW = GAIN_LOG + IN_W - OUT_W + 1;
localparam SHIFT = SHIFT_RAW < 0 ? 0 : SHIFT_RAW;
localparam CNT_W = LOG_R < 1 ? 1 : LOG_R;

initial begin
    if (NCH < 1) begin
        $error("psdrx_cic_decim: NCH must be >= 1");
        $finish;
    end
    if (ORDER < 1 || ORDER > 6) begin
        $error("psdrx_cic_decim: ORDER must be in 1..6");
        $finish;
    end
    if (DECIM < 2) begin
        $error("psdrx_cic_decim: DECIM must be >= 2");
        $finish;
    end
    if (IN_W < 2 || OUT_W < 2) begin
        $error("psdrx_cic_decim: IN_W and OUT_W must be >= 2");
        $finish;
    end
end

reg [CNT_W-1:0] cnt_reg;
reg             dec_reg;
reg [ORDER-1:0] comb_valid_reg;
reg             out_valid_reg;

/* verilator lint_off UNUSEDSIGNAL */
wire [ORDER:0] comb_valid_next = {comb_valid_reg, dec_reg};
/* verilator lint_on UNUSEDSIGNAL */
wire period_last = cnt_reg == DECIM[CNT_W-1:0] - 1'b1;

assign in_period_last = period_last;
assign busy = dec_reg || (|comb_valid_reg) || out_valid_reg;
assign out_valid = out_valid_reg;

always @(posedge clk) begin
    if (rst) begin
        cnt_reg <= {CNT_W{1'b0}};
        dec_reg <= 1'b0;
        comb_valid_reg <= {ORDER{1'b0}};
        out_valid_reg <= 1'b0;
    end else begin
        dec_reg <= 1'b0;
        if (in_valid) begin
            if (period_last) begin
                cnt_reg <= {CNT_W{1'b0}};
                dec_reg <= 1'b1;
            end else begin
                cnt_reg <= cnt_reg + 1'b1;
            end
        end
        comb_valid_reg <= comb_valid_next[ORDER-1:0];
        out_valid_reg <= comb_valid_reg[ORDER-1];
    end
end

genvar ch, k;
generate
    for (ch = 0; ch < NCH; ch = ch + 1) begin : g_lane
        reg  [ACC_W-1:0] integ_reg [0:ORDER-1];
        reg  [ACC_W-1:0] comb_reg  [0:ORDER-1];
        reg  [ACC_W-1:0] delay_reg [0:ORDER-1];
        reg  [OUT_W-1:0] out_reg;
        reg              sat_reg;
        wire [OUT_W-1:0] scaled;
        wire             scaled_sat;
        wire [IN_W-1:0]  x = in_data[ch*IN_W +: IN_W];

        for (k = 0; k < ORDER; k = k + 1) begin : g_stage
            // integrator input: the sample (stage 0) or the previous stage
            wire [ACC_W-1:0] integ_in;
            // comb input: the last integrator (stage 0) or the previous comb
            wire [ACC_W-1:0] comb_in;
            wire             comb_en;
            if (k == 0) begin : g_first
                assign integ_in = {{(ACC_W-IN_W){x[IN_W-1]}}, x};
                assign comb_in = integ_reg[ORDER-1];
                assign comb_en = dec_reg;
            end else begin : g_next
                assign integ_in = integ_reg[k-1];
                assign comb_in = comb_reg[k-1];
                assign comb_en = comb_valid_reg[k-1];
            end
            always @(posedge clk) begin
                if (rst) begin
                    integ_reg[k] <= {ACC_W{1'b0}};
                    delay_reg[k] <= {ACC_W{1'b0}};
                    comb_reg[k] <= {ACC_W{1'b0}};
                end else begin
                    if (in_valid) begin
                        integ_reg[k] <= integ_reg[k] + integ_in;
                    end
                    if (comb_en) begin
                        comb_reg[k] <= comb_in - delay_reg[k];
                        delay_reg[k] <= comb_in;
                    end
                end
            end
        end

        psdrx_sat_shift #(
            .IN_W(ACC_W), .OUT_W(OUT_W), .SHIFT(SHIFT), .ROUND(0)
        ) scale_inst (
            .in(comb_reg[ORDER-1]), .out(scaled), .sat(scaled_sat)
        );

        always @(posedge clk) begin
            if (rst) begin
                out_reg <= {OUT_W{1'b0}};
                sat_reg <= 1'b0;
            end else begin
                sat_reg <= 1'b0;
                if (comb_valid_reg[ORDER-1]) begin
                    out_reg <= scaled;
                    sat_reg <= scaled_sat;
                end
            end
        end

        assign out_data[ch*OUT_W +: OUT_W] = out_reg;
        assign out_sat[ch] = sat_reg;
    end
endgenerate

endmodule

`resetall
