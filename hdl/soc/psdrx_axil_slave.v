// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_axil_slave: AXI4-Lite slave -> psdrx register bus.
 *
 * AW and W are accepted independently and in any order, each into its own one-entry
 * holding register (AWREADY / WREADY high while that register is empty); when both hold a
 * beat and the B channel is free, one write request is issued on the register bus. The
 * read side works the same way with AR and R. B and R wait for BREADY / RREADY for as
 * long as the master likes (back-pressure on every channel). Reads and writes proceed
 * independently. Responses: OKAY, or SLVERR when the register file reports an unmapped
 * address (reg_*_err). AWPROT / ARPROT are ignored.
 *
 * Register bus (see psdrx_regs): reg_wr_en / reg_rd_en are one-cycle requests, the
 * addresses and data stay stable until the matching reg_*_ack.
 */
module psdrx_axil_slave #
(
    // AXI address width (byte address of the register window)
    parameter ADDR_WIDTH = 16,
    // AXI data width (only 32 is supported)
    parameter DATA_WIDTH = 32,
    // byte-lane strobe width
    parameter STRB_WIDTH = DATA_WIDTH / 8
)
(
    input  wire                   clk,
    input  wire                   rst,

    /*
     * AXI4-Lite slave
     */
    input  wire [ADDR_WIDTH-1:0]  s_axil_awaddr,
    input  wire [2:0]             s_axil_awprot,
    input  wire                   s_axil_awvalid,
    output wire                   s_axil_awready,
    input  wire [DATA_WIDTH-1:0]  s_axil_wdata,
    input  wire [STRB_WIDTH-1:0]  s_axil_wstrb,
    input  wire                   s_axil_wvalid,
    output wire                   s_axil_wready,
    output wire [1:0]             s_axil_bresp,
    output wire                   s_axil_bvalid,
    input  wire                   s_axil_bready,
    input  wire [ADDR_WIDTH-1:0]  s_axil_araddr,
    input  wire [2:0]             s_axil_arprot,
    input  wire                   s_axil_arvalid,
    output wire                   s_axil_arready,
    output wire [DATA_WIDTH-1:0]  s_axil_rdata,
    output wire [1:0]             s_axil_rresp,
    output wire                   s_axil_rvalid,
    input  wire                   s_axil_rready,

    /*
     * Register bus master
     */
    output wire [ADDR_WIDTH-1:0]  reg_wr_addr,
    output wire [DATA_WIDTH-1:0]  reg_wr_data,
    output wire [STRB_WIDTH-1:0]  reg_wr_strb,
    output wire                   reg_wr_en,
    input  wire                   reg_wr_ack,
    input  wire                   reg_wr_err,
    output wire [ADDR_WIDTH-1:0]  reg_rd_addr,
    output wire                   reg_rd_en,
    input  wire [DATA_WIDTH-1:0]  reg_rd_data,
    input  wire                   reg_rd_ack,
    input  wire                   reg_rd_err
);

initial begin
    if (DATA_WIDTH != 32) begin
        $error("%m: DATA_WIDTH must be 32");
        $finish;
    end
    if (STRB_WIDTH * 8 != DATA_WIDTH) begin
        $error("%m: STRB_WIDTH must be DATA_WIDTH / 8");
        $finish;
    end
    if (ADDR_WIDTH < 3 || ADDR_WIDTH > 32) begin
        $error("%m: ADDR_WIDTH must be 3 .. 32");
        $finish;
    end
end

localparam [1:0] RESP_OKAY = 2'b00, RESP_SLVERR = 2'b10;

// protection attributes are not used
wire [5:0] unused_prot = {s_axil_awprot, s_axil_arprot};

// ------------------------------------------------------------------ write side
reg                  aw_full_reg, aw_full_next;
reg [ADDR_WIDTH-1:0] aw_addr_reg, aw_addr_next;
reg                  w_full_reg, w_full_next;
reg [DATA_WIDTH-1:0] w_data_reg, w_data_next;
reg [STRB_WIDTH-1:0] w_strb_reg, w_strb_next;
reg                  wr_busy_reg, wr_busy_next;
reg                  wr_en_reg, wr_en_next;
reg                  bvalid_reg, bvalid_next;
reg [1:0]            bresp_reg, bresp_next;
reg                  awready_reg, awready_next;
reg                  wready_reg, wready_next;

always @* begin
    aw_full_next = aw_full_reg;
    aw_addr_next = aw_addr_reg;
    w_full_next = w_full_reg;
    w_data_next = w_data_reg;
    w_strb_next = w_strb_reg;
    wr_busy_next = wr_busy_reg;
    wr_en_next = 1'b0;
    bvalid_next = bvalid_reg && !s_axil_bready;
    bresp_next = bresp_reg;

    if (s_axil_awvalid && awready_reg) begin
        aw_full_next = 1'b1;
        aw_addr_next = s_axil_awaddr;
    end
    if (s_axil_wvalid && wready_reg) begin
        w_full_next = 1'b1;
        w_data_next = s_axil_wdata;
        w_strb_next = s_axil_wstrb;
    end

    if (aw_full_reg && w_full_reg && !wr_busy_reg && !bvalid_reg) begin
        wr_en_next = 1'b1;
        wr_busy_next = 1'b1;
    end

    if (wr_busy_reg && reg_wr_ack) begin
        wr_busy_next = 1'b0;
        aw_full_next = 1'b0;
        w_full_next = 1'b0;
        bvalid_next = 1'b1;
        bresp_next = reg_wr_err ? RESP_SLVERR : RESP_OKAY;
    end

    awready_next = !aw_full_next;
    wready_next = !w_full_next;
end

always @(posedge clk) begin
    aw_addr_reg <= aw_addr_next;
    w_data_reg <= w_data_next;
    w_strb_reg <= w_strb_next;
    bresp_reg <= bresp_next;
    if (rst) begin
        aw_full_reg <= 1'b0;
        w_full_reg <= 1'b0;
        wr_busy_reg <= 1'b0;
        wr_en_reg <= 1'b0;
        bvalid_reg <= 1'b0;
        awready_reg <= 1'b0;
        wready_reg <= 1'b0;
    end else begin
        aw_full_reg <= aw_full_next;
        w_full_reg <= w_full_next;
        wr_busy_reg <= wr_busy_next;
        wr_en_reg <= wr_en_next;
        bvalid_reg <= bvalid_next;
        awready_reg <= awready_next;
        wready_reg <= wready_next;
    end
end

assign s_axil_awready = awready_reg;
assign s_axil_wready = wready_reg;
assign s_axil_bvalid = bvalid_reg;
assign s_axil_bresp = bresp_reg;
assign reg_wr_addr = aw_addr_reg;
assign reg_wr_data = w_data_reg;
assign reg_wr_strb = w_strb_reg;
assign reg_wr_en = wr_en_reg;

// ------------------------------------------------------------------ read side
reg                  ar_full_reg, ar_full_next;
reg [ADDR_WIDTH-1:0] ar_addr_reg, ar_addr_next;
reg                  rd_busy_reg, rd_busy_next;
reg                  rd_en_reg, rd_en_next;
reg                  rvalid_reg, rvalid_next;
reg [DATA_WIDTH-1:0] rdata_reg, rdata_next;
reg [1:0]            rresp_reg, rresp_next;
reg                  arready_reg, arready_next;

always @* begin
    ar_full_next = ar_full_reg;
    ar_addr_next = ar_addr_reg;
    rd_busy_next = rd_busy_reg;
    rd_en_next = 1'b0;
    rvalid_next = rvalid_reg && !s_axil_rready;
    rdata_next = rdata_reg;
    rresp_next = rresp_reg;

    if (s_axil_arvalid && arready_reg) begin
        ar_full_next = 1'b1;
        ar_addr_next = s_axil_araddr;
    end

    if (ar_full_reg && !rd_busy_reg && !rvalid_reg) begin
        rd_en_next = 1'b1;
        rd_busy_next = 1'b1;
    end

    if (rd_busy_reg && reg_rd_ack) begin
        rd_busy_next = 1'b0;
        ar_full_next = 1'b0;
        rvalid_next = 1'b1;
        rdata_next = reg_rd_err ? {DATA_WIDTH{1'b0}} : reg_rd_data;
        rresp_next = reg_rd_err ? RESP_SLVERR : RESP_OKAY;
    end

    arready_next = !ar_full_next;
end

always @(posedge clk) begin
    ar_addr_reg <= ar_addr_next;
    rdata_reg <= rdata_next;
    rresp_reg <= rresp_next;
    if (rst) begin
        ar_full_reg <= 1'b0;
        rd_busy_reg <= 1'b0;
        rd_en_reg <= 1'b0;
        rvalid_reg <= 1'b0;
        arready_reg <= 1'b0;
    end else begin
        ar_full_reg <= ar_full_next;
        rd_busy_reg <= rd_busy_next;
        rd_en_reg <= rd_en_next;
        rvalid_reg <= rvalid_next;
        arready_reg <= arready_next;
    end
end

assign s_axil_arready = arready_reg;
assign s_axil_rvalid = rvalid_reg;
assign s_axil_rdata = rdata_reg;
assign s_axil_rresp = rresp_reg;
assign reg_rd_addr = ar_addr_reg;
assign reg_rd_en = rd_en_reg;

`ifdef FORMAL
// Invariants of the holding registers, checked by the formal harness (sim/formal, make
// formal; it holds rst in its first cycle); they also make its k-induction go through
// (the harness sees the ports only).
always @* begin
    if (!rst) begin
        // a request in flight holds both beats and no response is waiting
        if (wr_busy_reg) assert(aw_full_reg && w_full_reg && !bvalid_reg);
        if (rd_busy_reg) assert(ar_full_reg && !rvalid_reg);
        // the request strobe belongs to the request in flight
        if (wr_en_reg) assert(wr_busy_reg);
        if (rd_en_reg) assert(rd_busy_reg);
    end
end
`endif

endmodule

`resetall
