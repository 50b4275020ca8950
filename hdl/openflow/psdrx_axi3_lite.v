// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_axi3_lite: AXI3 slave (the Zynq PS7's M_AXI_GP0, 32-bit data, 12-bit IDs) ->
 * AXI4-Lite master, for the open-flow top (hdl/openflow/psdrx_open_top.v), doing what the
 * AXI interconnect's protocol converter does in the Vivado block design.
 *
 * One transaction per direction at a time (reads and writes independent). A burst
 * (ARLEN/AWLEN + 1 beats, FIXED or INCR; WRAP is treated as INCR) becomes one AXI4-Lite
 * transaction per beat, the address advancing by 2^SIZE bytes for INCR. BID/RID echo the
 * transaction's ID; RLAST marks the last beat; BRESP is the worst response of the beats.
 * The Lite address is the low LITE_AW bits of the AXI3 address (the 64 KiB window).
 */
module psdrx_axi3_lite #
(
    parameter ID_W = 12,
    parameter LITE_AW = 16
)
(
    input  wire                clk,
    input  wire                rst,

    /*
     * AXI3 slave
     */
    input  wire [ID_W-1:0]     s_axi_awid,
    input  wire [31:0]         s_axi_awaddr,
    input  wire [3:0]          s_axi_awlen,
    input  wire [1:0]          s_axi_awsize,
    input  wire [1:0]          s_axi_awburst,
    input  wire [2:0]          s_axi_awprot,
    input  wire                s_axi_awvalid,
    output wire                s_axi_awready,
    input  wire [31:0]         s_axi_wdata,
    input  wire [3:0]          s_axi_wstrb,
    input  wire                s_axi_wvalid,
    output wire                s_axi_wready,
    output wire [ID_W-1:0]     s_axi_bid,
    output wire [1:0]          s_axi_bresp,
    output wire                s_axi_bvalid,
    input  wire                s_axi_bready,
    input  wire [ID_W-1:0]     s_axi_arid,
    input  wire [31:0]         s_axi_araddr,
    input  wire [3:0]          s_axi_arlen,
    input  wire [1:0]          s_axi_arsize,
    input  wire [1:0]          s_axi_arburst,
    input  wire [2:0]          s_axi_arprot,
    input  wire                s_axi_arvalid,
    output wire                s_axi_arready,
    output wire [ID_W-1:0]     s_axi_rid,
    output wire [31:0]         s_axi_rdata,
    output wire [1:0]          s_axi_rresp,
    output wire                s_axi_rlast,
    output wire                s_axi_rvalid,
    input  wire                s_axi_rready,

    /*
     * AXI4-Lite master
     */
    output wire [LITE_AW-1:0]  m_axil_awaddr,
    output wire [2:0]          m_axil_awprot,
    output wire                m_axil_awvalid,
    input  wire                m_axil_awready,
    output wire [31:0]         m_axil_wdata,
    output wire [3:0]          m_axil_wstrb,
    output wire                m_axil_wvalid,
    input  wire                m_axil_wready,
    input  wire [1:0]          m_axil_bresp,
    input  wire                m_axil_bvalid,
    output wire                m_axil_bready,
    output wire [LITE_AW-1:0]  m_axil_araddr,
    output wire [2:0]          m_axil_arprot,
    output wire                m_axil_arvalid,
    input  wire                m_axil_arready,
    input  wire [31:0]         m_axil_rdata,
    input  wire [1:0]          m_axil_rresp,
    input  wire                m_axil_rvalid,
    output wire                m_axil_rready
);

localparam [1:0] BURST_FIXED = 2'b00;

// ------------------------------------------------------------------ write side
localparam [2:0] W_IDLE = 3'd0, W_DATA = 3'd1, W_LITE = 3'd2, W_RESP = 3'd3, W_B = 3'd4;

reg [2:0]        w_state_reg;
reg [ID_W-1:0]   w_id_reg;
reg [31:0]       w_addr_reg;
reg [3:0]        w_left_reg;
reg [1:0]        w_size_reg;
reg              w_fixed_reg;
reg [2:0]        w_prot_reg;
reg [31:0]       w_data_reg;
reg [3:0]        w_strb_reg;
reg              w_aw_done_reg, w_w_done_reg;
reg [1:0]        w_resp_reg;

always @(posedge clk) begin
    case (w_state_reg)
    W_IDLE: begin
        if (s_axi_awvalid) begin
            w_id_reg <= s_axi_awid;
            w_addr_reg <= s_axi_awaddr;
            w_left_reg <= s_axi_awlen;
            w_size_reg <= s_axi_awsize;
            w_fixed_reg <= s_axi_awburst == BURST_FIXED;
            w_prot_reg <= s_axi_awprot;
            w_resp_reg <= 2'b00;
            w_state_reg <= W_DATA;
        end
    end
    W_DATA: begin
        if (s_axi_wvalid) begin
            w_data_reg <= s_axi_wdata;
            w_strb_reg <= s_axi_wstrb;
            w_aw_done_reg <= 1'b0;
            w_w_done_reg <= 1'b0;
            w_state_reg <= W_LITE;
        end
    end
    W_LITE: begin
        if (m_axil_awready) w_aw_done_reg <= 1'b1;
        if (m_axil_wready) w_w_done_reg <= 1'b1;
        if ((w_aw_done_reg || m_axil_awready) && (w_w_done_reg || m_axil_wready))
            w_state_reg <= W_RESP;
    end
    W_RESP: begin
        if (m_axil_bvalid) begin
            if (m_axil_bresp > w_resp_reg) w_resp_reg <= m_axil_bresp;
            if (w_left_reg == 4'd0) begin
                w_state_reg <= W_B;
            end else begin
                w_left_reg <= w_left_reg - 4'd1;
                if (!w_fixed_reg) w_addr_reg <= w_addr_reg + (32'd1 << w_size_reg);
                w_state_reg <= W_DATA;
            end
        end
    end
    W_B: begin
        if (s_axi_bready) w_state_reg <= W_IDLE;
    end
    default: w_state_reg <= W_IDLE;
    endcase
    if (rst) begin
        w_state_reg <= W_IDLE;
    end
end

assign s_axi_awready  = w_state_reg == W_IDLE;
assign s_axi_wready   = w_state_reg == W_DATA;
assign s_axi_bid      = w_id_reg;
assign s_axi_bresp    = w_resp_reg;
assign s_axi_bvalid   = w_state_reg == W_B;
assign m_axil_awaddr  = w_addr_reg[LITE_AW-1:0];
assign m_axil_awprot  = w_prot_reg;
assign m_axil_awvalid = w_state_reg == W_LITE && !w_aw_done_reg;
assign m_axil_wdata   = w_data_reg;
assign m_axil_wstrb   = w_strb_reg;
assign m_axil_wvalid  = w_state_reg == W_LITE && !w_w_done_reg;
assign m_axil_bready  = w_state_reg == W_RESP;

// ------------------------------------------------------------------ read side
localparam [1:0] R_IDLE = 2'd0, R_LITE = 2'd1, R_DATA = 2'd2;

reg [1:0]        r_state_reg;
reg [ID_W-1:0]   r_id_reg;
reg [31:0]       r_addr_reg;
reg [3:0]        r_left_reg;
reg [1:0]        r_size_reg;
reg              r_fixed_reg;
reg [2:0]        r_prot_reg;

always @(posedge clk) begin
    case (r_state_reg)
    R_IDLE: begin
        if (s_axi_arvalid) begin
            r_id_reg <= s_axi_arid;
            r_addr_reg <= s_axi_araddr;
            r_left_reg <= s_axi_arlen;
            r_size_reg <= s_axi_arsize;
            r_fixed_reg <= s_axi_arburst == BURST_FIXED;
            r_prot_reg <= s_axi_arprot;
            r_state_reg <= R_LITE;
        end
    end
    R_LITE: begin
        if (m_axil_arready) r_state_reg <= R_DATA;
    end
    R_DATA: begin
        if (m_axil_rvalid && s_axi_rready) begin
            if (r_left_reg == 4'd0) begin
                r_state_reg <= R_IDLE;
            end else begin
                r_left_reg <= r_left_reg - 4'd1;
                if (!r_fixed_reg) r_addr_reg <= r_addr_reg + (32'd1 << r_size_reg);
                r_state_reg <= R_LITE;
            end
        end
    end
    default: r_state_reg <= R_IDLE;
    endcase
    if (rst) begin
        r_state_reg <= R_IDLE;
    end
end

assign s_axi_arready  = r_state_reg == R_IDLE;
assign s_axi_rid      = r_id_reg;
assign s_axi_rdata    = m_axil_rdata;
assign s_axi_rresp    = m_axil_rresp;
assign s_axi_rlast    = r_left_reg == 4'd0;
assign s_axi_rvalid   = r_state_reg == R_DATA && m_axil_rvalid;
assign m_axil_araddr  = r_addr_reg[LITE_AW-1:0];
assign m_axil_arprot  = r_prot_reg;
assign m_axil_arvalid = r_state_reg == R_LITE;
assign m_axil_rready  = r_state_reg == R_DATA && s_axi_rready;

endmodule

`resetall
