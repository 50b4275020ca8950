// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_top: the whole PL of psdrx, referenced as an RTL module in the Vivado block design.
 *
 *   adc_clk = clk / ADC_CLK_DIV (psdrx_adc_clkgen), forwarded to both ADCs; ADC pins
 *   (adc_clk domain) -> psdrx_adc_frontend (capture + Gray FIFO crossing, PL test
 *   source with replay record, source select) -> psdrx_core (register block on M_AXI_GP0 at
 *   0x43C0_0000, tone path, Gold path, capture-on-read result areas, level interrupt).
 *
 * clk is FCLK_CLK0 (100 MHz), rst the synchronous active-high peripheral reset of the
 * proc_sys_reset on FCLK_RESET0_N. rst is stretched to RST_STRETCH fabric cycles; the
 * stretched reset is synchronised into adc_clk for the ADC domain and resets the fabric side
 * (frontend and core), so the fabric leaves reset after the ADC domain was reset. Pins: constraints/psdrx_microzed.xdc,
 * block diagram: docs/pl_block_diagram.md, registers: docs/regmap.md.
 */
module psdrx_top #
(
    // number of ADC channels (the register map is laid out for 4)
    parameter NCH = 4,
    // ADC resolution in bits
    parameter ADC_W = 12,
    // 1: the ADCs output offset binary, 0: two's complement
    parameter ADC_OFFSET_BINARY = 0,
    // log2 of the replay record depth in samples
    parameter REC_AW = 12,
    // number of tone bands (a noise-reference band is added)
    parameter NBANDS = 4,
    // tone-path decimation ratio
    parameter DECIM = 25,
    // number of Gold code slots
    parameter NSLOTS = 4,
    // ADC samples per Gold half chip
    parameter SPH = 100,
    // fabric clock cycles per ADC sample clock (10: 10 MS/s from 100 MHz)
    parameter ADC_CLK_DIV = 10,
    // fabric cycles the reset is stretched to before it enters the ADC clock domain
    parameter RST_STRETCH = 128
)
(
    (* X_INTERFACE_INFO = "xilinx.com:signal:clock:1.0 clk CLK" *)
    (* X_INTERFACE_PARAMETER = "ASSOCIATED_BUSIF s_axil, ASSOCIATED_RESET rst, FREQ_HZ 100000000" *)
    input  wire                  clk,
    (* X_INTERFACE_INFO = "xilinx.com:signal:reset:1.0 rst RST" *)
    (* X_INTERFACE_PARAMETER = "POLARITY ACTIVE_HIGH" *)
    input  wire                  rst,

    /*
     * AXI4-Lite slave (from M_AXI_GP0 through the interconnect), 64 KiB window
     */
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil AWADDR" *)
    (* X_INTERFACE_PARAMETER = "PROTOCOL AXI4LITE, DATA_WIDTH 32, ADDR_WIDTH 16" *)
    input  wire [15:0]           s_axil_awaddr,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil AWPROT" *)
    input  wire [2:0]            s_axil_awprot,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil AWVALID" *)
    input  wire                  s_axil_awvalid,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil AWREADY" *)
    output wire                  s_axil_awready,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil WDATA" *)
    input  wire [31:0]           s_axil_wdata,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil WSTRB" *)
    input  wire [3:0]            s_axil_wstrb,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil WVALID" *)
    input  wire                  s_axil_wvalid,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil WREADY" *)
    output wire                  s_axil_wready,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil BRESP" *)
    output wire [1:0]            s_axil_bresp,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil BVALID" *)
    output wire                  s_axil_bvalid,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil BREADY" *)
    input  wire                  s_axil_bready,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil ARADDR" *)
    input  wire [15:0]           s_axil_araddr,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil ARPROT" *)
    input  wire [2:0]            s_axil_arprot,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil ARVALID" *)
    input  wire                  s_axil_arvalid,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil ARREADY" *)
    output wire                  s_axil_arready,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil RDATA" *)
    output wire [31:0]           s_axil_rdata,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil RRESP" *)
    output wire [1:0]            s_axil_rresp,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil RVALID" *)
    output wire                  s_axil_rvalid,
    (* X_INTERFACE_INFO = "xilinx.com:interface:aximm:1.0 s_axil RREADY" *)
    input  wire                  s_axil_rready,

    /*
     * Level interrupt to IRQ_F2P[0]
     */
    (* X_INTERFACE_INFO = "xilinx.com:signal:interrupt:1.0 irq INTERRUPT" *)
    (* X_INTERFACE_PARAMETER = "SENSITIVITY LEVEL_HIGH" *)
    output wire                  irq,

    /*
     * ADC pins: NCH parallel-CMOS channels (docs/adc.md) and the forwarded sample clocks
     */
    output wire                  adc_clk0_out,
    output wire                  adc_clk1_out,
    input  wire [NCH*ADC_W-1:0]  adc_data,
    input  wire [NCH-1:0]        adc_otr
);

initial begin
    if (REC_AW < 1 || REC_AW > 16) begin
        $error("%m: REC_AW must be 1 .. 16");
        $finish;
    end
    if (RST_STRETCH < 8 * ADC_CLK_DIV || RST_STRETCH > 1024) begin
        $error("%m: RST_STRETCH must be 8*ADC_CLK_DIV .. 1024");
        $finish;
    end
end

// ------------------------------------------------------------------ ADC clock
wire adc_clk;
psdrx_adc_clkgen #(
    .DIV(ADC_CLK_DIV)
)
adc_clkgen_inst (
    .clk(clk),
    .adc_clk(adc_clk),
    .adc_clk0_out(adc_clk0_out),
    .adc_clk1_out(adc_clk1_out)
);

// ------------------------------------------------------------------ ADC-domain reset
reg [10:0] rst_cnt_reg;
reg        rst_long_reg;
always @(posedge clk) begin
    if (rst) begin
        rst_cnt_reg <= RST_STRETCH[10:0];
        rst_long_reg <= 1'b1;
    end else if (rst_cnt_reg != 11'd0) begin
        rst_cnt_reg <= rst_cnt_reg - 11'd1;
        rst_long_reg <= 1'b1;
    end else begin
        rst_long_reg <= 1'b0;
    end
end

// The fabric side leaves reset with the stretched reset, after the ADC domain (whose flags
// cross back as levels) has been reset itself: no stale ADC-domain state at start-up.
wire fab_rst = rst_long_reg;

wire adc_rst;
psdrx_sync_bit #(
    .WIDTH(1),
    .STAGES(3),
    .RESET_VAL(1'b1)
)
adc_rst_sync_inst (
    .clk(adc_clk),
    .rst(1'b0),
    .in(rst_long_reg),
    .out(adc_rst)
);

// ------------------------------------------------------------------ sample source
wire [16*NCH-1:0] smp_tdata;
wire              smp_tvalid, smp_tready;
wire              src_sel, adc_en;
wire [2:0]        tsrc_mode;
wire [15:0]       tsrc_rate;
wire [63:0]       tsrc_value;
wire [16:0]       replay_len;
wire              replay_wr_en;
wire [15:0]       replay_wr_addr;
wire [63:0]       replay_wr_data;
wire [NCH-1:0]    stat_adc_otr;
wire              stat_adc_fifo_ovf;
wire              adc_flags_clear;

localparam [16:0] REC_DEPTH = 17'd1 << REC_AW;
// replay length saturated to the record depth (never truncated), index checked
wire [REC_AW:0] rec_len = (replay_len > REC_DEPTH) ? REC_DEPTH[REC_AW:0] : replay_len[REC_AW:0];
wire replay_addr_ok = {1'b0, replay_wr_addr} < REC_DEPTH;
reg  replay_addr_err_reg;
always @(posedge clk) begin
    replay_addr_err_reg <= !fab_rst && replay_wr_en && !replay_addr_ok;
end

psdrx_adc_frontend #(
    .NCH(NCH),
    .ADC_W(ADC_W),
    .OFFSET_BINARY(ADC_OFFSET_BINARY),
    .FIFO_ADDR_W(4),
    .REC_AW(REC_AW)
)
frontend_inst (
    .adc_clk(adc_clk),
    .adc_rst(adc_rst),
    .adc_data(adc_data),
    .adc_otr(adc_otr),
    .clk(clk),
    .rst(fab_rst),
    .cfg_adc_enable(adc_en),
    .cfg_src(src_sel),
    .cfg_tst_mode(tsrc_mode),
    .cfg_tst_rate(tsrc_rate),
    .cfg_tst_value(tsrc_value[16*NCH-1:0]),
    .cfg_rec_len(rec_len),
    .rec_wr_en(replay_wr_en && replay_addr_ok),
    .rec_wr_addr(replay_wr_addr[REC_AW-1:0]),
    .rec_wr_data(replay_wr_data[16*NCH-1:0]),
    .m_axis_tdata(smp_tdata),
    .m_axis_tvalid(smp_tvalid),
    .m_axis_tready(smp_tready),
    .stat_adc_otr(stat_adc_otr),
    .stat_adc_fifo_ovf(stat_adc_fifo_ovf),
    .flags_clear(adc_flags_clear)
);

// ------------------------------------------------------------------ core
psdrx_core #(
    .NCH(NCH),
    .NBANDS(NBANDS),
    .DECIM(DECIM),
    .NSLOTS(NSLOTS),
    .SPH(SPH),
    .REPLAY_LOG2(REC_AW)
)
core_inst (
    .clk(clk),
    .rst(fab_rst),
    .s_axil_awaddr(s_axil_awaddr),
    .s_axil_awprot(s_axil_awprot),
    .s_axil_awvalid(s_axil_awvalid),
    .s_axil_awready(s_axil_awready),
    .s_axil_wdata(s_axil_wdata),
    .s_axil_wstrb(s_axil_wstrb),
    .s_axil_wvalid(s_axil_wvalid),
    .s_axil_wready(s_axil_wready),
    .s_axil_bresp(s_axil_bresp),
    .s_axil_bvalid(s_axil_bvalid),
    .s_axil_bready(s_axil_bready),
    .s_axil_araddr(s_axil_araddr),
    .s_axil_arprot(s_axil_arprot),
    .s_axil_arvalid(s_axil_arvalid),
    .s_axil_arready(s_axil_arready),
    .s_axil_rdata(s_axil_rdata),
    .s_axil_rresp(s_axil_rresp),
    .s_axil_rvalid(s_axil_rvalid),
    .s_axil_rready(s_axil_rready),
    .irq(irq),
    .s_axis_tdata(smp_tdata),
    .s_axis_tvalid(smp_tvalid),
    .s_axis_tready(smp_tready),
    .src_sel(src_sel),
    .adc_en(adc_en),
    .tsrc_mode(tsrc_mode),
    .tsrc_rate(tsrc_rate),
    .tsrc_value(tsrc_value),
    .replay_len(replay_len),
    .replay_wr_en(replay_wr_en),
    .replay_wr_addr(replay_wr_addr),
    .replay_wr_data(replay_wr_data),
    .adc_sat(|stat_adc_otr),
    .adc_ovf(stat_adc_fifo_ovf),
    .replay_addr_err(replay_addr_err_reg),
    .adc_flags_clear(adc_flags_clear)
);

endmodule

`resetall
