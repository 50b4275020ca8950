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
 * integrators are latched and a time-shared comb engine runs the ORDER comb
 * stages (c = x - d, d = x, mod 2**ACC_W) of the lanes: SER lane groups one after
 * the other (SER = 4 when NCH is a multiple of 4, else 2 or 1), G = NCH/SER lanes
 * ch = l*SER + g in parallel, one stage per cycle, the comb delays in LUT-RAM
 * (cleared after rst, busy meanwhile). Each lane's last comb value goes through
 * psdrx_sat_shift (floor, >> SHIFT) to OUT_W bits with saturation; all lanes are
 * output together (out_valid pulse, out_sat per lane).
 * Gain DECIM**ORDER / 2**SHIFT (SHIFT leaves one bit of headroom).
 * Latency: last beat of a period -> out_valid after SER*ORDER + 3 cycles; busy is
 * high from the last beat to out_valid, so the next period's last beat waits
 * (the tone path's in_period_last / busy handshake).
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
        $error("%m: NCH must be >= 1");
        $finish;
    end
    if (ORDER < 1 || ORDER > 6) begin
        $error("%m: ORDER must be in 1..6");
        $finish;
    end
    if (DECIM < 2) begin
        $error("%m: DECIM must be >= 2");
        $finish;
    end
    if (IN_W < 2 || OUT_W < 2) begin
        $error("%m: IN_W and OUT_W must be >= 2");
        $finish;
    end
end

// comb engine shape
localparam SER = (NCH % 4 == 0) ? 4 : (NCH % 2 == 0) ? 2 : 1;
localparam G = NCH / SER;
localparam GW = (SER > 1) ? $clog2(SER) : 1;
localparam KW = (ORDER > 1) ? $clog2(ORDER) : 1;
localparam DA_W = GW + KW;

reg [CNT_W-1:0] cnt_reg;
reg             dec_reg;
reg             run_reg;
reg [GW-1:0]    g_reg;
reg [KW-1:0]    k_reg;
reg             fin_reg;
reg [GW-1:0]    fin_g_reg;
reg             out_valid_reg;
reg             clr_reg;
reg [DA_W-1:0]  clr_addr_reg;

wire period_last = cnt_reg == DECIM[CNT_W-1:0] - 1'b1;
wire k_last = {{(32-KW){1'b0}}, k_reg} == ORDER - 1;
wire g_last = {{(32-GW){1'b0}}, g_reg} == SER - 1;

assign in_period_last = period_last;
assign busy = dec_reg || run_reg || fin_reg || out_valid_reg || clr_reg;
assign out_valid = out_valid_reg;

always @(posedge clk) begin
    if (rst) begin
        cnt_reg <= {CNT_W{1'b0}};
        dec_reg <= 1'b0;
        run_reg <= 1'b0;
        g_reg <= {GW{1'b0}};
        k_reg <= {KW{1'b0}};
        fin_reg <= 1'b0;
        out_valid_reg <= 1'b0;
        clr_reg <= 1'b1;
        clr_addr_reg <= {DA_W{1'b0}};
    end else begin
        dec_reg <= 1'b0;
        fin_reg <= 1'b0;
        out_valid_reg <= 1'b0;
        if (in_valid) begin
            if (period_last) begin
                cnt_reg <= {CNT_W{1'b0}};
                dec_reg <= 1'b1;
            end else begin
                cnt_reg <= cnt_reg + 1'b1;
            end
        end
        if (clr_reg) begin
            clr_addr_reg <= clr_addr_reg + 1'b1;
            if (&clr_addr_reg) begin
                clr_reg <= 1'b0;
            end
        end
        if (dec_reg) begin
            run_reg <= 1'b1;
            g_reg <= {GW{1'b0}};
            k_reg <= {KW{1'b0}};
        end
        if (run_reg) begin
            if (k_last) begin
                k_reg <= {KW{1'b0}};
                // the last stage of group g is in acc next cycle
                fin_reg <= 1'b1;
                if (g_last) begin
                    run_reg <= 1'b0;
                end else begin
                    g_reg <= g_reg + 1'b1;
                end
            end else begin
                k_reg <= k_reg + 1'b1;
            end
        end
        out_valid_reg <= fin_reg && ({{(32-GW){1'b0}}, fin_g_reg} == SER - 1);
    end
    fin_g_reg <= g_reg;
end

wire [NCH*ACC_W-1:0] snap_flat;

genvar ch, k, un;
generate
    // integrators: every lane on every accepted beat
    for (ch = 0; ch < NCH; ch = ch + 1) begin : g_lane
        reg  [ACC_W-1:0] integ_reg [0:ORDER-1];
        reg  [ACC_W-1:0] snap_reg;
        wire [IN_W-1:0]  x = in_data[ch*IN_W +: IN_W];

        for (k = 0; k < ORDER; k = k + 1) begin : g_stage
            // integrator input: the sample (stage 0) or the previous stage
            wire [ACC_W-1:0] integ_in;
            if (k == 0) begin : g_first
                assign integ_in = {{(ACC_W-IN_W){x[IN_W-1]}}, x};
            end else begin : g_next
                assign integ_in = integ_reg[k-1];
            end
            always @(posedge clk) begin
                if (rst) begin
                    integ_reg[k] <= {ACC_W{1'b0}};
                end else if (in_valid) begin
                    integ_reg[k] <= integ_reg[k] + integ_in;
                end
            end
        end

        // the period's last integrator value, held for the comb engine
        always @(posedge clk) begin
            if (dec_reg) begin
                snap_reg <= integ_reg[ORDER-1];
            end
        end
        assign snap_flat[ch*ACC_W +: ACC_W] = snap_reg;
    end

    // comb units: unit un runs lanes un*SER + g, g = 0 .. SER-1, one stage per cycle
    for (un = 0; un < G; un = un + 1) begin : g_unit
        reg  [ACC_W-1:0] delay_mem [0:(1<<DA_W)-1];
        reg  [ACC_W-1:0] acc_reg;
        reg  [ACC_W-1:0] snap_sel;
        reg  [SER-1:0]   pend_reg;
        reg  [OUT_W-1:0] out_reg [0:SER-1];
        reg  [SER-1:0]   sat_reg;
        wire [OUT_W-1:0] scaled;
        wire             scaled_sat;
        integer gi;

        always @* begin
            snap_sel = snap_flat[(un*SER)*ACC_W +: ACC_W];
            for (gi = 1; gi < SER; gi = gi + 1) begin
                if ({{(32-GW){1'b0}}, g_reg} == gi) begin
                    snap_sel = snap_flat[(un*SER + gi)*ACC_W +: ACC_W];
                end
            end
        end

        wire [DA_W-1:0]  d_addr = {g_reg, k_reg};
        wire [ACC_W-1:0] comb_in = (k_reg == {KW{1'b0}}) ? snap_sel : acc_reg;
        wire [ACC_W-1:0] comb_d = delay_mem[d_addr];

        always @(posedge clk) begin
            if (clr_reg) begin
                delay_mem[clr_addr_reg] <= {ACC_W{1'b0}};
            end else if (run_reg) begin
                delay_mem[d_addr] <= comb_in;
            end
            if (run_reg) begin
                acc_reg <= comb_in - comb_d;
            end
        end

        psdrx_sat_shift #(
            .IN_W(ACC_W), .OUT_W(OUT_W), .SHIFT(SHIFT), .ROUND(0)
        ) scale_inst (
            .in(acc_reg), .out(scaled), .sat(scaled_sat)
        );

        for (k = 0; k < SER; k = k + 1) begin : g_out
            always @(posedge clk) begin
                if (rst) begin
                    out_reg[k] <= {OUT_W{1'b0}};
                    pend_reg[k] <= 1'b0;
                    sat_reg[k] <= 1'b0;
                end else begin
                    if (fin_reg && {{(32-GW){1'b0}}, fin_g_reg} == k) begin
                        out_reg[k] <= scaled;
                        pend_reg[k] <= scaled_sat;
                    end
                    // saturation pulses come with out_valid
                    sat_reg[k] <= 1'b0;
                    if (fin_reg && {{(32-GW){1'b0}}, fin_g_reg} == SER - 1) begin
                        sat_reg[k] <= (k == SER - 1) ? scaled_sat : pend_reg[k];
                    end
                end
            end
            assign out_data[(un*SER + k)*OUT_W +: OUT_W] = out_reg[k];
            assign out_sat[un*SER + k] = sat_reg[k];
        end
    end
endgenerate

endmodule

`resetall
