// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_adc_capture: capture of NCH parallel-CMOS ADC channels (two AD9238-class
 * dual 12-bit ADCs for NCH = 4, see docs/adc.md) in the ADC clock domain and
 * crossing into the fabric clock domain through psdrx_async_fifo (Gray pointers).
 *
 * ADC domain: input registers (IOB), optional offset-binary -> two's complement
 * conversion, one FIFO write per adc_clk while enabled. FIFO full drops the sample
 * and sets a sticky overflow flag (crossed back as a level).
 * Fabric domain: AXI4-Stream of 16-bit lanes {ch[NCH-1], ..., ch[0]}, sign-extended;
 * the out-of-range (OTR) bit of each channel travels with its sample and sets
 * stat_otr[ch] (sticky, the "ADC saturated" flag). flags_clear clears both.
 */
module psdrx_adc_capture #
(
    // number of ADC channels
    parameter NCH = 4,
    // ADC resolution in bits
    parameter ADC_W = 12,
    // 1: the ADC outputs offset binary (DFS low), 0: two's complement (DFS high)
    parameter OFFSET_BINARY = 0,
    // log2 of the clock-crossing FIFO depth
    parameter FIFO_ADDR_W = 4
)
(
    // ADC clock domain
    input  wire                  adc_clk,
    input  wire                  adc_rst,
    input  wire [NCH*ADC_W-1:0]  adc_data,
    input  wire [NCH-1:0]        adc_otr,

    // fabric clock domain
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  enable,
    output wire [16*NCH-1:0]     m_axis_tdata,
    output wire                  m_axis_tvalid,
    input  wire                  m_axis_tready,
    output wire [NCH-1:0]        stat_otr,
    output wire                  stat_fifo_ovf,
    input  wire                  flags_clear
);

localparam FW = NCH*(ADC_W+1);

initial begin
    if (NCH < 1) begin
        $error("%m: NCH must be >= 1");
        $finish;
    end
    if (ADC_W < 2 || ADC_W > 16) begin
        $error("%m: ADC_W must be in 2..16");
        $finish;
    end
    if (OFFSET_BINARY != 0 && OFFSET_BINARY != 1) begin
        $error("%m: OFFSET_BINARY must be 0 or 1");
        $finish;
    end
end

// ---------------- ADC clock domain ----------------
(* IOB = "TRUE" *) reg [NCH*ADC_W-1:0] adc_data_reg;
(* IOB = "TRUE" *) reg [NCH-1:0]       adc_otr_reg;
reg [FW-1:0] wr_data_reg;
reg          wr_valid_reg;
reg          ovf_adc_reg;
reg          clr_seen_reg;
reg          clr_toggle_reg;
wire         enable_adc;
wire         clr_toggle_adc;
wire         fifo_s_ready;

psdrx_sync_bit #(.WIDTH(2), .STAGES(2)) to_adc_sync (
    .clk(adc_clk), .rst(adc_rst), .in({clr_toggle_reg, enable}), .out({clr_toggle_adc, enable_adc})
);

integer i;
always @(posedge adc_clk) begin
    adc_data_reg <= adc_data;
    adc_otr_reg <= adc_otr;
    for (i = 0; i < NCH; i = i + 1) begin
        wr_data_reg[i*(ADC_W+1) +: ADC_W] <= adc_data_reg[i*ADC_W +: ADC_W] ^
            (OFFSET_BINARY ? {1'b1, {(ADC_W-1){1'b0}}} : {ADC_W{1'b0}});
        wr_data_reg[i*(ADC_W+1) + ADC_W] <= adc_otr_reg[i];
    end
    if (adc_rst) begin
        wr_valid_reg <= 1'b0;
        ovf_adc_reg <= 1'b0;
        clr_seen_reg <= 1'b0;
    end else begin
        wr_valid_reg <= enable_adc;
        clr_seen_reg <= clr_toggle_adc;
        if (clr_toggle_adc != clr_seen_reg) begin
            ovf_adc_reg <= 1'b0;
        end else if (wr_valid_reg && !fifo_s_ready) begin
            ovf_adc_reg <= 1'b1;
        end
    end
end

// ---------------- crossing ----------------
wire [FW-1:0] rd_data;
wire          rd_valid;

psdrx_async_fifo #(.WIDTH(FW), .ADDR_W(FIFO_ADDR_W)) fifo_inst (
    .s_clk(adc_clk), .s_rst(adc_rst), .s_data(wr_data_reg), .s_valid(wr_valid_reg), .s_ready(fifo_s_ready),
    .m_clk(clk), .m_rst(rst), .m_data(rd_data), .m_valid(rd_valid), .m_ready(m_axis_tready)
);

// ---------------- fabric clock domain ----------------
reg [NCH-1:0] otr_reg;
wire          ovf_sync;
integer       j;

psdrx_sync_bit #(.WIDTH(1), .STAGES(2)) ovf_sync_inst (
    .clk(clk), .rst(rst), .in(ovf_adc_reg), .out(ovf_sync)
);

always @(posedge clk) begin
    if (rst) begin
        clr_toggle_reg <= 1'b0;
        otr_reg <= {NCH{1'b0}};
    end else begin
        if (flags_clear) begin
            clr_toggle_reg <= !clr_toggle_reg;
            otr_reg <= {NCH{1'b0}};
        end else if (rd_valid && m_axis_tready) begin
            for (j = 0; j < NCH; j = j + 1) begin
                otr_reg[j] <= otr_reg[j] | rd_data[j*(ADC_W+1) + ADC_W];
            end
        end
    end
end

genvar ch;
generate
    for (ch = 0; ch < NCH; ch = ch + 1) begin : g_lane
        wire [ADC_W-1:0] v = rd_data[ch*(ADC_W+1) +: ADC_W];
        if (ADC_W < 16) begin : g_ext
            assign m_axis_tdata[ch*16 +: 16] = {{(16-ADC_W){v[ADC_W-1]}}, v};
        end else begin : g_full
            assign m_axis_tdata[ch*16 +: 16] = v;
        end
    end
endgenerate

assign m_axis_tvalid = rd_valid;
assign stat_otr = otr_reg;
assign stat_fifo_ovf = ovf_sync;

endmodule

`resetall
