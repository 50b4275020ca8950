/*
 * psdrx `sock:` co-simulation protocol (docs/cosim_protocol.md): the one definition of its
 * version, opcodes, statuses and frame layout, shared by the client (src/regio.c), the
 * Verilator co-simulation server (sim/cosim/psdrx_cosim.cpp) and the test server
 * (tests/sock_server.c). C and C++.
 *
 * Request (12 bytes): uint32 op, uint32 addr, uint32 data. Response (8 bytes): int32 status,
 * uint32 data. Every word little-endian.
 */
#ifndef PSDRX_SOCK_PROTO_H
#define PSDRX_SOCK_PROTO_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PSDRX_SOCK_PROTO_VERSION 1u

/* request opcodes (request word 0) */
enum {
    PSDRX_SOCK_OP_READ32 = 1,   /* addr: byte offset; response data: the value */
    PSDRX_SOCK_OP_WRITE32 = 2,  /* addr, data: the value */
    PSDRX_SOCK_OP_WAIT_IRQ = 3, /* data: timeout in ms of PL time; response data: irq count */
    PSDRX_SOCK_OP_HELLO = 4,    /* data: the client's protocol version; response: the server's */
};

/* response statuses (response word 0) */
enum {
    PSDRX_SOCK_ST_OK = 0,
    PSDRX_SOCK_ST_SLVERR = 1,      /* unmapped address / bus error */
    PSDRX_SOCK_ST_TIMEOUT = 2,     /* WAIT_IRQ: no interrupt within the timeout */
    PSDRX_SOCK_ST_BAD_REQUEST = 3, /* unknown op, unaligned address */
    PSDRX_SOCK_ST_END = 4,         /* the simulated PL's sample record is used up */
};

/* frame layout: byte offsets of the words and the frame sizes */
enum {
    PSDRX_SOCK_REQ_OP = 0,
    PSDRX_SOCK_REQ_ADDR = 4,
    PSDRX_SOCK_REQ_DATA = 8,
    PSDRX_SOCK_REQ_BYTES = 12,
    PSDRX_SOCK_RESP_STATUS = 0,
    PSDRX_SOCK_RESP_DATA = 4,
    PSDRX_SOCK_RESP_BYTES = 8,
};

/* one little-endian word at b */
static inline uint32_t psdrx_sock_get32(const unsigned char *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static inline void psdrx_sock_put32(unsigned char *b, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        b[i] = (unsigned char)(v >> (8 * i));
}

/* a request frame */
static inline void psdrx_sock_pack_req(unsigned char q[PSDRX_SOCK_REQ_BYTES], uint32_t op,
                                       uint32_t addr, uint32_t data)
{
    psdrx_sock_put32(q + PSDRX_SOCK_REQ_OP, op);
    psdrx_sock_put32(q + PSDRX_SOCK_REQ_ADDR, addr);
    psdrx_sock_put32(q + PSDRX_SOCK_REQ_DATA, data);
}

/* a response frame */
static inline void psdrx_sock_pack_resp(unsigned char r[PSDRX_SOCK_RESP_BYTES], int32_t status,
                                        uint32_t data)
{
    psdrx_sock_put32(r + PSDRX_SOCK_RESP_STATUS, (uint32_t)status);
    psdrx_sock_put32(r + PSDRX_SOCK_RESP_DATA, data);
}

#ifdef __cplusplus
}
#endif

#endif
