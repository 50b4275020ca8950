// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_async_fifo: dual-clock FIFO with Gray-coded pointers, each synchronised
 * through psdrx_sync_bit (2 stages) into the other domain. Depth 2**ADDR_W.
 * Valid/ready handshake on both sides (AXI4-Stream like); the read side has a
 * registered output (first word falls through after ~3 read clocks).
 *
 * Resets: s_rst (write domain) and m_rst (read domain) must be asserted together
 * (overlapping in time) so that both pointers restart at zero.
 */
module psdrx_async_fifo #
(
    // data width in bits
    parameter WIDTH = 64,
    // log2 of the depth (>= 2)
    parameter ADDR_W = 4
)
(
    // write side
    input  wire             s_clk,
    input  wire             s_rst,
    input  wire [WIDTH-1:0] s_data,
    input  wire             s_valid,
    output wire             s_ready,

    // read side
    input  wire             m_clk,
    input  wire             m_rst,
    output wire [WIDTH-1:0] m_data,
    output wire             m_valid,
    input  wire             m_ready
);

initial begin
    if (ADDR_W < 2) begin
        $error("%m: ADDR_W must be >= 2");
        $finish;
    end
    if (WIDTH < 1) begin
        $error("%m: WIDTH must be >= 1");
        $finish;
    end
end

localparam PW = ADDR_W + 1;

reg [WIDTH-1:0] mem [0:(2**ADDR_W)-1];

// ---------------- write domain ----------------
reg  [PW-1:0] wr_bin_reg;
reg  [PW-1:0] wr_gray_reg;
wire [PW-1:0] rd_gray_sync;
reg           full_reg;

wire [PW-1:0] wr_bin_next = wr_bin_reg + {{(PW-1){1'b0}}, 1'b1};
wire [PW-1:0] wr_gray_next = wr_bin_next ^ (wr_bin_next >> 1);
wire          wr_en = s_valid && !full_reg;

assign s_ready = !full_reg;

always @(posedge s_clk) begin
    if (wr_en) begin
        mem[wr_bin_reg[ADDR_W-1:0]] <= s_data;
    end
end

always @(posedge s_clk) begin
    if (s_rst) begin
        wr_bin_reg <= {PW{1'b0}};
        wr_gray_reg <= {PW{1'b0}};
        full_reg <= 1'b0;
    end else begin
        if (wr_en) begin
            wr_bin_reg <= wr_bin_next;
            wr_gray_reg <= wr_gray_next;
            full_reg <= wr_gray_next == {~rd_gray_sync[PW-1:PW-2], rd_gray_sync[PW-3:0]};
        end else begin
            full_reg <= wr_gray_reg == {~rd_gray_sync[PW-1:PW-2], rd_gray_sync[PW-3:0]};
        end
    end
end

// ---------------- read domain ----------------
reg  [PW-1:0]    rd_bin_reg;
reg  [PW-1:0]    rd_gray_reg;
wire [PW-1:0]    wr_gray_sync;
reg  [WIDTH-1:0] m_data_reg;
reg              m_valid_reg;

wire [PW-1:0] rd_bin_next = rd_bin_reg + {{(PW-1){1'b0}}, 1'b1};
wire          empty = rd_gray_reg == wr_gray_sync;
wire          rd_en = !empty && (!m_valid_reg || m_ready);

assign m_data = m_data_reg;
assign m_valid = m_valid_reg;

always @(posedge m_clk) begin
    if (m_rst) begin
        rd_bin_reg <= {PW{1'b0}};
        rd_gray_reg <= {PW{1'b0}};
        m_valid_reg <= 1'b0;
    end else begin
        if (rd_en) begin
            m_data_reg <= mem[rd_bin_reg[ADDR_W-1:0]];
            m_valid_reg <= 1'b1;
            rd_bin_reg <= rd_bin_next;
            rd_gray_reg <= rd_bin_next ^ (rd_bin_next >> 1);
        end else if (m_ready) begin
            m_valid_reg <= 1'b0;
        end
    end
end

// ---------------- pointer crossings ----------------
psdrx_sync_bit #(.WIDTH(PW), .STAGES(2)) rd2wr_sync (
    .clk(s_clk), .rst(s_rst), .in(rd_gray_reg), .out(rd_gray_sync)
);

psdrx_sync_bit #(.WIDTH(PW), .STAGES(2)) wr2rd_sync (
    .clk(m_clk), .rst(m_rst), .in(wr_gray_reg), .out(wr_gray_sync)
);

endmodule

`resetall
