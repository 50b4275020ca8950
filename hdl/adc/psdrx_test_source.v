// SPDX-License-Identifier: MIT
`resetall
`timescale 1ns / 1ps
`default_nettype none

/*
 * psdrx_test_source: PL sample source that replaces the ADC (board without optics).
 *
 * cfg_mode: 0 off (no beats), 1 constant (lane c = cfg_value[c]), 2 ramp (lane c
 * starts at 0 and adds cfg_value[c] per beat, wrapping in 12 bits), 3 PRBS (one
 * 16-bit LFSR x^16+x^14+x^13+x^11+1 per lane, seeds 0xACE1 ^ 0x1111*c, 12 low bits),
 * 4 replay (beats rec[0], rec[1], ... rec[len-1], rec[0], ... from a record of
 * 2**REC_AW beats loaded through the write port; len = cfg_rec_len clamped to
 * 1 .. 2**REC_AW, taken one cycle after it is set). Other modes are off. Every change
 * of cfg_mode restarts the pattern.
 * One beat every cfg_rate cycles (0 or 1: every cycle); a beat not accepted waits
 * (no loss). Lanes are 16-bit two's complement, ADC values in 12 bits (sign-extended)
 * for ramp and PRBS; constant and replay lanes are passed as written.
 */
module psdrx_test_source #
(
    // number of lanes
    parameter NCH = 4,
    // log2 of the replay record depth (beats)
    parameter REC_AW = 10
)
(
    input  wire                  clk,
    input  wire                  rst,

    input  wire [2:0]            cfg_mode,
    input  wire [15:0]           cfg_rate,
    input  wire [16*NCH-1:0]     cfg_value,
    input  wire [REC_AW:0]       cfg_rec_len,

    input  wire                  rec_wr_en,
    input  wire [REC_AW-1:0]     rec_wr_addr,
    input  wire [16*NCH-1:0]     rec_wr_data,

    output wire [16*NCH-1:0]     m_axis_tdata,
    output wire                  m_axis_tvalid,
    input  wire                  m_axis_tready
);

localparam [2:0] MODE_CONST = 3'd1, MODE_RAMP = 3'd2, MODE_PRBS = 3'd3, MODE_REPLAY = 3'd4;
localparam DEPTH = 1 << REC_AW;

initial begin
    if (NCH < 1 || REC_AW < 1 || REC_AW > 16) begin
        $error("%m: NCH must be >= 1 and REC_AW in 1..16");
        $finish;
    end
end

reg [16*NCH-1:0] rec_mem [0:DEPTH-1];
reg [16*NCH-1:0] rec_q_reg;
reg [REC_AW-1:0] rd_addr_reg;
reg [2:0]        mode_reg;
reg [15:0]       cnt_reg;
reg [16*NCH-1:0] m_tdata_reg;
reg              m_tvalid_reg;
reg [12*NCH-1:0] ramp_reg;
reg [16*NCH-1:0] lfsr_reg;

wire restart = cfg_mode != mode_reg;
wire active = mode_reg == MODE_CONST || mode_reg == MODE_RAMP || mode_reg == MODE_PRBS ||
              mode_reg == MODE_REPLAY;
wire load = !restart && active && cnt_reg == 16'd0 && (!m_tvalid_reg || m_axis_tready);

// the clamped replay length, registered: the length register's decode stays off the path
// from rd_addr_reg to the record's read address (the length is set before the mode)
wire [REC_AW:0]   len_in = (cfg_rec_len == {(REC_AW+1){1'b0}}) ? {{REC_AW{1'b0}}, 1'b1} :
                           (cfg_rec_len > DEPTH) ? DEPTH[REC_AW:0] : cfg_rec_len;
reg  [REC_AW:0]   len;
always @(posedge clk) begin
    len <= len_in;
end
wire [REC_AW:0]   rd_addr_inc = {1'b0, rd_addr_reg} + 1'b1;
wire [REC_AW-1:0] rd_addr_step = (rd_addr_inc >= len) ? {REC_AW{1'b0}} : rd_addr_inc[REC_AW-1:0];
wire [REC_AW-1:0] rd_addr_next = restart ? {REC_AW{1'b0}} :
                                 (load && mode_reg == MODE_REPLAY) ? rd_addr_step : rd_addr_reg;

always @(posedge clk) begin
    if (rec_wr_en) begin
        rec_mem[rec_wr_addr] <= rec_wr_data;
    end
    rec_q_reg <= rec_mem[rd_addr_next];
end

// next beat of the current pattern
reg [16*NCH-1:0] beat;
integer c;
always @(*) begin
    for (c = 0; c < NCH; c = c + 1) begin
        case (mode_reg)
            MODE_CONST:  beat[c*16 +: 16] = cfg_value[c*16 +: 16];
            MODE_RAMP:   beat[c*16 +: 16] = {{4{ramp_reg[c*12 + 11]}}, ramp_reg[c*12 +: 12]};
            MODE_PRBS:   beat[c*16 +: 16] = {{4{lfsr_reg[c*16 + 11]}}, lfsr_reg[c*16 +: 12]};
            default:     beat[c*16 +: 16] = rec_q_reg[c*16 +: 16];
        endcase
    end
end

always @(posedge clk) begin
    if (rst) begin
        mode_reg <= 3'd0;
        cnt_reg <= 16'd0;
        m_tvalid_reg <= 1'b0;
        rd_addr_reg <= {REC_AW{1'b0}};
        ramp_reg <= {12*NCH{1'b0}};
        for (c = 0; c < NCH; c = c + 1) begin
            lfsr_reg[c*16 +: 16] <= 16'hACE1 ^ (16'h1111 * c[15:0]);
        end
    end else begin
        rd_addr_reg <= rd_addr_next;
        if (restart) begin
            mode_reg <= cfg_mode;
            cnt_reg <= 16'd0;
            m_tvalid_reg <= 1'b0;
            ramp_reg <= {12*NCH{1'b0}};
            for (c = 0; c < NCH; c = c + 1) begin
                lfsr_reg[c*16 +: 16] <= 16'hACE1 ^ (16'h1111 * c[15:0]);
            end
        end else begin
            if (m_tvalid_reg && m_axis_tready) begin
                m_tvalid_reg <= 1'b0;
            end
            if (cnt_reg != 16'd0) begin
                cnt_reg <= cnt_reg - 16'd1;
            end
            if (load) begin
                m_tdata_reg <= beat;
                m_tvalid_reg <= 1'b1;
                cnt_reg <= (cfg_rate > 16'd1) ? cfg_rate - 16'd1 : 16'd0;
                for (c = 0; c < NCH; c = c + 1) begin
                    ramp_reg[c*12 +: 12] <= ramp_reg[c*12 +: 12] + cfg_value[c*16 +: 12];
                    lfsr_reg[c*16 +: 16] <= {lfsr_reg[c*16 +: 15],
                        lfsr_reg[c*16 + 15] ^ lfsr_reg[c*16 + 13] ^ lfsr_reg[c*16 + 12] ^ lfsr_reg[c*16 + 10]};
                end
            end
        end
    end
end

assign m_axis_tdata = m_tdata_reg;
assign m_axis_tvalid = m_tvalid_reg;

endmodule

`resetall
