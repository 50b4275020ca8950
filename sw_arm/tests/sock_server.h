/* Small in-process server of the sock: co-simulation protocol (docs/cosim_protocol.md) for
 * the transport tests: a 64 KiB register array (MAGIC / VERSION preset), SLVERR at and above
 * 0x8000, an interrupt raised by the test (level, cleared by W1C at IRQ_STATUS). */
#ifndef PSDRX_TEST_SOCK_SERVER_H
#define PSDRX_TEST_SOCK_SERVER_H

#include <pthread.h>
#include <stdint.h>

typedef struct {
    char path[108];
    int lfd;
    pthread_t th;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    uint32_t regs[0x4000];
    uint32_t irq_count;
    int irq_level;
    int hello_version;      /* version answered to HELLO */
    int stop;
    unsigned n_requests;
} sock_server;

int sock_server_start(sock_server *s, const char *path);
void sock_server_raise(sock_server *s, unsigned n);  /* n interrupts (count += n, level 1) */
void sock_server_stop(sock_server *s);

#endif
