// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_open_top: the top of the open FPGA flow (yosys -> nextpnr-himbaechel-xilinx ->
 * Project X-Ray, mk/open.mk), the same PL as the Vivado block design
 * (scripts/vivado/build.tcl) with the parts Vivado's IP provides written out:
 *
 *   PS7             the Zynq processing system primitive: FCLK_CLK0 (100 MHz, set by the
 *                   boot loader's PS configuration as in the block design) through a BUFG
 *                   is psdrx_top's clk and M_AXI_GP0's clock; IRQ_F2P[0] = psdrx_top irq
 *   psdrx_axi3_lite M_AXI_GP0 (AXI3) -> psdrx_top's AXI4-Lite slave (the interconnect's
 *                   protocol conversion); the address's low 16 bits select the register,
 *                   the window 0x43C0_0000 / 64 KiB is the one the block design assigns
 *                   (the open top does not decode the upper bits: the whole GP0 range
 *                   aliases the window)
 *   reset           FCLK_RESET0_N synchronised to clk and held for RST_HOLD cycles, active
 *                   high (proc_sys_reset's peripheral_reset)
 *
 * The board ports are psdrx_top's ADC pins, with the pins of constraints/psdrx_microzed.xdc.
 */
module psdrx_open_top #
(
    parameter RST_HOLD = 16
)
(
    output wire         adc_clk0_out,
    output wire         adc_clk1_out,
    input  wire [47:0]  adc_data,
    input  wire [3:0]   adc_otr
);

// ------------------------------------------------------------------ PS7
wire [3:0]  fclk;
wire [3:0]  fclk_resetn;
wire        clk;
wire        irq;

wire [11:0] gp0_awid, gp0_arid, gp0_wid;
wire [31:0] gp0_awaddr, gp0_araddr, gp0_wdata;
wire [3:0]  gp0_awlen, gp0_arlen, gp0_wstrb;
wire [1:0]  gp0_awsize, gp0_arsize, gp0_awburst, gp0_arburst;
wire [2:0]  gp0_awprot, gp0_arprot;
wire        gp0_awvalid, gp0_awready, gp0_wvalid, gp0_wready, gp0_wlast;
wire [11:0] gp0_bid, gp0_rid;
wire [1:0]  gp0_bresp, gp0_rresp;
wire        gp0_bvalid, gp0_bready, gp0_arvalid, gp0_arready;
wire [31:0] gp0_rdata;
wire        gp0_rlast, gp0_rvalid, gp0_rready;

PS7 ps7_inst (
    .FCLKCLK(fclk),
    .FCLKRESETN(fclk_resetn),
    .FCLKCLKTRIGN(4'b0000),
    .IRQF2P({19'd0, irq}),
    .MAXIGP0ACLK(clk),
    .MAXIGP0AWID(gp0_awid),
    .MAXIGP0AWADDR(gp0_awaddr),
    .MAXIGP0AWLEN(gp0_awlen),
    .MAXIGP0AWSIZE(gp0_awsize),
    .MAXIGP0AWBURST(gp0_awburst),
    .MAXIGP0AWPROT(gp0_awprot),
    .MAXIGP0AWVALID(gp0_awvalid),
    .MAXIGP0AWREADY(gp0_awready),
    .MAXIGP0WID(gp0_wid),
    .MAXIGP0WDATA(gp0_wdata),
    .MAXIGP0WSTRB(gp0_wstrb),
    .MAXIGP0WLAST(gp0_wlast),
    .MAXIGP0WVALID(gp0_wvalid),
    .MAXIGP0WREADY(gp0_wready),
    .MAXIGP0BID(gp0_bid),
    .MAXIGP0BRESP(gp0_bresp),
    .MAXIGP0BVALID(gp0_bvalid),
    .MAXIGP0BREADY(gp0_bready),
    .MAXIGP0ARID(gp0_arid),
    .MAXIGP0ARADDR(gp0_araddr),
    .MAXIGP0ARLEN(gp0_arlen),
    .MAXIGP0ARSIZE(gp0_arsize),
    .MAXIGP0ARBURST(gp0_arburst),
    .MAXIGP0ARPROT(gp0_arprot),
    .MAXIGP0ARVALID(gp0_arvalid),
    .MAXIGP0ARREADY(gp0_arready),
    .MAXIGP0RID(gp0_rid),
    .MAXIGP0RDATA(gp0_rdata),
    .MAXIGP0RRESP(gp0_rresp),
    .MAXIGP0RLAST(gp0_rlast),
    .MAXIGP0RVALID(gp0_rvalid),
    .MAXIGP0RREADY(gp0_rready)
);

BUFG fclk0_bufg_inst (.I(fclk[0]), .O(clk));

// ------------------------------------------------------------------ reset
reg [1:0] rstn_sync_reg = 2'b00;
reg [4:0] rst_cnt_reg = 5'd0;
reg       rst_reg = 1'b1;
always @(posedge clk) begin
    rstn_sync_reg <= {rstn_sync_reg[0], fclk_resetn[0]};
    if (!rstn_sync_reg[1]) begin
        rst_cnt_reg <= 5'd0;
        rst_reg <= 1'b1;
    end else if (rst_cnt_reg != RST_HOLD[4:0]) begin
        rst_cnt_reg <= rst_cnt_reg + 5'd1;
        rst_reg <= 1'b1;
    end else begin
        rst_reg <= 1'b0;
    end
end

// ------------------------------------------------------------------ AXI3 -> AXI4-Lite
wire [15:0] axil_awaddr, axil_araddr;
wire [2:0]  axil_awprot, axil_arprot;
wire [31:0] axil_wdata, axil_rdata;
wire [3:0]  axil_wstrb;
wire [1:0]  axil_bresp, axil_rresp;
wire        axil_awvalid, axil_awready, axil_wvalid, axil_wready, axil_bvalid, axil_bready;
wire        axil_arvalid, axil_arready, axil_rvalid, axil_rready;

psdrx_axi3_lite #(
    .ID_W(12),
    .LITE_AW(16)
)
gp0_bridge_inst (
    .clk(clk),
    .rst(rst_reg),
    .s_axi_awid(gp0_awid),
    .s_axi_awaddr(gp0_awaddr),
    .s_axi_awlen(gp0_awlen),
    .s_axi_awsize(gp0_awsize),
    .s_axi_awburst(gp0_awburst),
    .s_axi_awprot(gp0_awprot),
    .s_axi_awvalid(gp0_awvalid),
    .s_axi_awready(gp0_awready),
    .s_axi_wdata(gp0_wdata),
    .s_axi_wstrb(gp0_wstrb),
    .s_axi_wvalid(gp0_wvalid),
    .s_axi_wready(gp0_wready),
    .s_axi_bid(gp0_bid),
    .s_axi_bresp(gp0_bresp),
    .s_axi_bvalid(gp0_bvalid),
    .s_axi_bready(gp0_bready),
    .s_axi_arid(gp0_arid),
    .s_axi_araddr(gp0_araddr),
    .s_axi_arlen(gp0_arlen),
    .s_axi_arsize(gp0_arsize),
    .s_axi_arburst(gp0_arburst),
    .s_axi_arprot(gp0_arprot),
    .s_axi_arvalid(gp0_arvalid),
    .s_axi_arready(gp0_arready),
    .s_axi_rid(gp0_rid),
    .s_axi_rdata(gp0_rdata),
    .s_axi_rresp(gp0_rresp),
    .s_axi_rlast(gp0_rlast),
    .s_axi_rvalid(gp0_rvalid),
    .s_axi_rready(gp0_rready),
    .m_axil_awaddr(axil_awaddr),
    .m_axil_awprot(axil_awprot),
    .m_axil_awvalid(axil_awvalid),
    .m_axil_awready(axil_awready),
    .m_axil_wdata(axil_wdata),
    .m_axil_wstrb(axil_wstrb),
    .m_axil_wvalid(axil_wvalid),
    .m_axil_wready(axil_wready),
    .m_axil_bresp(axil_bresp),
    .m_axil_bvalid(axil_bvalid),
    .m_axil_bready(axil_bready),
    .m_axil_araddr(axil_araddr),
    .m_axil_arprot(axil_arprot),
    .m_axil_arvalid(axil_arvalid),
    .m_axil_arready(axil_arready),
    .m_axil_rdata(axil_rdata),
    .m_axil_rresp(axil_rresp),
    .m_axil_rvalid(axil_rvalid),
    .m_axil_rready(axil_rready)
);

// ------------------------------------------------------------------ the PL
psdrx_top psdrx_inst (
    .clk(clk),
    .rst(rst_reg),
    .s_axil_awaddr(axil_awaddr),
    .s_axil_awprot(axil_awprot),
    .s_axil_awvalid(axil_awvalid),
    .s_axil_awready(axil_awready),
    .s_axil_wdata(axil_wdata),
    .s_axil_wstrb(axil_wstrb),
    .s_axil_wvalid(axil_wvalid),
    .s_axil_wready(axil_wready),
    .s_axil_bresp(axil_bresp),
    .s_axil_bvalid(axil_bvalid),
    .s_axil_bready(axil_bready),
    .s_axil_araddr(axil_araddr),
    .s_axil_arprot(axil_arprot),
    .s_axil_arvalid(axil_arvalid),
    .s_axil_arready(axil_arready),
    .s_axil_rdata(axil_rdata),
    .s_axil_rresp(axil_rresp),
    .s_axil_rvalid(axil_rvalid),
    .s_axil_rready(axil_rready),
    .irq(irq),
    .adc_clk0_out(adc_clk0_out),
    .adc_clk1_out(adc_clk1_out),
    .adc_data(adc_data),
    .adc_otr(adc_otr)
);

endmodule

`resetall
