// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_adc_frontend: ADC capture + PL test source + source select, one AXI4-Stream
 * of 16-bit lanes {ch[NCH-1], ..., ch[0]} in the fabric clock domain.
 *
 * cfg_src = 0: ADC samples (the test source is paused); cfg_src = 1: test source
 * (the ADC stream is drained and dropped so its FIFO never overflows). The output
 * goes through a register slice (registered tdata/tvalid). Change cfg_src only
 * while the downstream path is disabled if a clean sample boundary matters.
 */
module psdrx_adc_frontend #
(
    // number of channels
    parameter NCH = 4,
    // ADC resolution in bits
    parameter ADC_W = 12,
    // 1: ADC outputs offset binary, 0: two's complement
    parameter OFFSET_BINARY = 0,
    // log2 of the clock-crossing FIFO depth
    parameter FIFO_ADDR_W = 4,
    // log2 of the replay record depth (beats)
    parameter REC_AW = 10
)
(
    // ADC pins (ADC clock domain)
    input  wire                  adc_clk,
    input  wire                  adc_rst,
    input  wire [NCH*ADC_W-1:0]  adc_data,
    input  wire [NCH-1:0]        adc_otr,

    // fabric clock domain
    input  wire                  clk,
    input  wire                  rst,

    // control
    input  wire                  cfg_adc_enable,
    input  wire                  cfg_src,
    input  wire [2:0]            cfg_tst_mode,
    input  wire [15:0]           cfg_tst_rate,
    input  wire [16*NCH-1:0]     cfg_tst_value,
    input  wire [REC_AW:0]       cfg_rec_len,
    input  wire                  rec_wr_en,
    input  wire [REC_AW-1:0]     rec_wr_addr,
    input  wire [16*NCH-1:0]     rec_wr_data,

    // sample stream
    output wire [16*NCH-1:0]     m_axis_tdata,
    output wire                  m_axis_tvalid,
    input  wire                  m_axis_tready,

    // status
    output wire [NCH-1:0]        stat_adc_otr,
    output wire                  stat_adc_fifo_ovf,
    input  wire                  flags_clear
);

initial begin
    if (NCH < 1) begin
        $error("%m: NCH must be >= 1");
        $finish;
    end
end

wire [16*NCH-1:0] adc_tdata, tst_tdata;
wire              adc_tvalid, tst_tvalid;
wire              slice_ready;
reg  [16*NCH-1:0] out_tdata_reg;
reg               out_tvalid_reg;

assign slice_ready = !out_tvalid_reg || m_axis_tready;

psdrx_adc_capture #(
    .NCH(NCH), .ADC_W(ADC_W), .OFFSET_BINARY(OFFSET_BINARY), .FIFO_ADDR_W(FIFO_ADDR_W)
) capture_inst (
    .adc_clk(adc_clk), .adc_rst(adc_rst), .adc_data(adc_data), .adc_otr(adc_otr),
    .clk(clk), .rst(rst), .enable(cfg_adc_enable),
    .m_axis_tdata(adc_tdata), .m_axis_tvalid(adc_tvalid),
    .m_axis_tready(cfg_src ? 1'b1 : slice_ready),
    .stat_otr(stat_adc_otr), .stat_fifo_ovf(stat_adc_fifo_ovf), .flags_clear(flags_clear)
);

psdrx_test_source #(.NCH(NCH), .REC_AW(REC_AW)) tst_inst (
    .clk(clk), .rst(rst),
    .cfg_mode(cfg_tst_mode), .cfg_rate(cfg_tst_rate), .cfg_value(cfg_tst_value),
    .cfg_rec_len(cfg_rec_len),
    .rec_wr_en(rec_wr_en), .rec_wr_addr(rec_wr_addr), .rec_wr_data(rec_wr_data),
    .m_axis_tdata(tst_tdata), .m_axis_tvalid(tst_tvalid),
    .m_axis_tready(cfg_src ? slice_ready : 1'b0)
);

wire              sel_valid = cfg_src ? tst_tvalid : adc_tvalid;
wire [16*NCH-1:0] sel_tdata = cfg_src ? tst_tdata : adc_tdata;

always @(posedge clk) begin
    if (rst) begin
        out_tvalid_reg <= 1'b0;
    end else if (slice_ready) begin
        out_tvalid_reg <= sel_valid;
    end
    if (slice_ready && sel_valid) begin
        out_tdata_reg <= sel_tdata;
    end
end

assign m_axis_tdata = out_tdata_reg;
assign m_axis_tvalid = out_tvalid_reg;

endmodule

`resetall
