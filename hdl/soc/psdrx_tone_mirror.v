/*
 * psdrx_tone_mirror: copies each result set the tone path publishes (read port behind a
 * lock, psdrx_tone_path) into a flat, atomically updated vector for the register block.
 *
 * On every res_valid pulse of the tone path: raise res_lock (the tone path's front buffer
 * then holds still), read the NCH x NBT window sums through res_rd_addr -> res_rd_data
 * (RD_LAT cycles), take res_seq, then update pub_sumsq and pub_seq in one cycle, pulse
 * pub_valid and drop the lock: res_valid to pub_valid is NCH*NBT + RD_LAT + 4 cycles; a set published
 * meanwhile waits behind the lock and is copied next. Entry e = band*NCH + ch of pub_sumsq
 * (64 bits each, zero-extended from RES_W) is the window sum of band `band`, channel `ch`.
 */

`resetall
`timescale 1ns / 1ps
`default_nettype none

module psdrx_tone_mirror #
(
    // number of channels
    parameter NCH = 4,
    // number of bands including the noise-reference band
    parameter NBT = 5,
    // band field width of the tone read address ({ch, band})
    parameter BW = 3,
    // channel field width of the tone read address
    parameter CHW = 2,
    // width of one window sum
    parameter RES_W = 51,
    // read latency of the tone path's result port in cycles
    parameter RD_LAT = 2
)
(
    input  wire                  clk,
    input  wire                  rst,

    /*
     * Tone path result port
     */
    output wire                  res_lock,
    output wire [CHW+BW-1:0]     res_rd_addr,
    input  wire [RES_W-1:0]      res_rd_data,
    input  wire [31:0]           res_seq,
    input  wire                  res_valid,

    /*
     * Published copy
     */
    output wire [64*NCH*NBT-1:0] pub_sumsq,
    output wire [31:0]           pub_seq,
    output wire                  pub_valid
);

localparam NENT = NCH * NBT;
localparam EW = (NENT > 1) ? $clog2(NENT) : 1;

initial begin
    if (NCH < 1 || NBT < 1) begin
        $error("Error: NCH and NBT must be >= 1 (instance %m)");
        $finish;
    end
    if (RES_W < 1 || RES_W > 64) begin
        $error("Error: RES_W must be 1 .. 64 (instance %m)");
        $finish;
    end
    if ((1 << BW) < NBT || (1 << CHW) < NCH) begin
        $error("Error: BW / CHW too narrow for NBT / NCH (instance %m)");
        $finish;
    end
    if (RD_LAT < 1 || RD_LAT > 8) begin
        $error("Error: RD_LAT must be 1 .. 8 (instance %m)");
        $finish;
    end
end

reg                  pending_reg;
reg                  busy_reg;
reg                  lock_reg;
reg                  issue_reg;
reg [EW-1:0]         issue_idx_reg;
reg [CHW+BW-1:0]     rd_addr_reg;
reg [RD_LAT:0]       tag_valid_reg;
reg [EW*(RD_LAT+1)-1:0] tag_idx_reg;
reg [64*NENT-1:0]    stage_reg;
reg [64*NENT-1:0]    pub_sumsq_reg;
reg [31:0]           pub_seq_reg;
reg                  pub_valid_reg;
reg                  publish_reg;

wire [EW-1:0] cap_idx = tag_idx_reg[EW*RD_LAT +: EW];
wire          cap_valid = tag_valid_reg[RD_LAT];
wire          cap_last = cap_valid && ({{(32-EW){1'b0}}, cap_idx} == NENT - 1);

// entry e = band*NCH + ch -> tone read address {ch, band}
reg [CHW-1:0] issue_ch_reg;
reg [BW-1:0]  issue_band_reg;

always @(posedge clk) begin
    // entries come back in index order: shift them in from the top (no address decoder)
    if (cap_valid) begin
        stage_reg <= {{{(64-RES_W){1'b0}}, res_rd_data}, stage_reg[64*NENT-1:64]};
    end
    tag_idx_reg <= {tag_idx_reg[EW*RD_LAT-1:0], issue_idx_reg};
    rd_addr_reg <= {issue_ch_reg, issue_band_reg};

    if (rst) begin
        pending_reg <= 1'b0;
        busy_reg <= 1'b0;
        lock_reg <= 1'b0;
        issue_reg <= 1'b0;
        issue_idx_reg <= {EW{1'b0}};
        issue_ch_reg <= {CHW{1'b0}};
        issue_band_reg <= {BW{1'b0}};
        tag_valid_reg <= {(RD_LAT+1){1'b0}};
        pub_sumsq_reg <= {64*NENT{1'b0}};
        pub_seq_reg <= 32'd0;
        pub_valid_reg <= 1'b0;
        publish_reg <= 1'b0;
    end else begin
        pub_valid_reg <= 1'b0;
        tag_valid_reg <= {tag_valid_reg[RD_LAT-1:0], issue_reg};
        if (res_valid) begin
            pending_reg <= 1'b1;
        end
        if (!busy_reg && pending_reg) begin
            // lock first: the front buffer may still flip at this edge, never after it
            busy_reg <= 1'b1;
            lock_reg <= 1'b1;
            pending_reg <= res_valid;
            issue_reg <= 1'b1;
            issue_idx_reg <= {EW{1'b0}};
            issue_ch_reg <= {CHW{1'b0}};
            issue_band_reg <= {BW{1'b0}};
        end
        if (issue_reg) begin
            if ({{(32-EW){1'b0}}, issue_idx_reg} == NENT - 1) begin
                issue_reg <= 1'b0;
            end else begin
                issue_idx_reg <= issue_idx_reg + 1'b1;
                if ({{(32-CHW){1'b0}}, issue_ch_reg} == NCH - 1) begin
                    issue_ch_reg <= {CHW{1'b0}};
                    issue_band_reg <= issue_band_reg + 1'b1;
                end else begin
                    issue_ch_reg <= issue_ch_reg + 1'b1;
                end
            end
        end
        publish_reg <= cap_last;
        if (publish_reg) begin
            pub_sumsq_reg <= stage_reg;
            pub_seq_reg <= res_seq;
            pub_valid_reg <= 1'b1;
            busy_reg <= 1'b0;
            lock_reg <= 1'b0;
        end
    end
end

assign res_lock = lock_reg;
assign res_rd_addr = rd_addr_reg;
assign pub_sumsq = pub_sumsq_reg;
assign pub_seq = pub_seq_reg;
assign pub_valid = pub_valid_reg;

endmodule

`resetall
