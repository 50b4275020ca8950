/* In-process sock: protocol server for tests (see sock_server.h). */
#include "sock_server.h"

#include <errno.h>
#include <stdio.h>
#include <poll.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <time.h>
#include <unistd.h>

#include "psdrx/sock_proto.h"
#include "psdrx_regs.h"

static int io_all(int fd, unsigned char *b, size_t n, int rd)
{
    size_t o = 0;
    while (o < n) {
        ssize_t k = rd ? recv(fd, b + o, n - o, 0) : send(fd, b + o, n - o, MSG_NOSIGNAL);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return -1;
        o += (size_t)k;
    }
    return 0;
}

static int stopping(sock_server *s)
{
    pthread_mutex_lock(&s->mu);
    int stop = s->stop;
    pthread_mutex_unlock(&s->mu);
    return stop;
}

/* hold a request unanswered until the server stops or the client goes away */
static void hold(sock_server *s, int fd)
{
    while (!stopping(s)) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        char c;
        if (poll(&p, 1, 10) > 0 && recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT) == 0)
            return; /* client closed */
    }
}

/* the response, at once or one byte per trickle_ms */
static int answer(sock_server *s, int fd, unsigned char *r, size_t n)
{
    if (s->hostile != SOCK_HOSTILE_TRICKLE)
        return io_all(fd, r, n, 0);
    for (size_t i = 0; i < n; i++) {
        if (stopping(s) || io_all(fd, r + i, 1, 0) != 0)
            return -1;
        if (i + 1 < n)
            usleep(s->trickle_ms * 1000u);
    }
    return 0;
}

static void serve(sock_server *s, int fd)
{
    unsigned char q[PSDRX_SOCK_REQ_BYTES], r[PSDRX_SOCK_RESP_BYTES];
    while (io_all(fd, q, sizeof q, 1) == 0) {
        uint32_t op = psdrx_sock_get32(q + PSDRX_SOCK_REQ_OP);
        uint32_t addr = psdrx_sock_get32(q + PSDRX_SOCK_REQ_ADDR);
        uint32_t data = psdrx_sock_get32(q + PSDRX_SOCK_REQ_DATA);
        int32_t st = PSDRX_SOCK_ST_OK;
        uint32_t out = 0;
        if (s->hostile == SOCK_HOSTILE_SILENT ||
            (s->hostile == SOCK_HOSTILE_SILENT_WAIT && op == PSDRX_SOCK_OP_WAIT_IRQ)) {
            hold(s, fd);
            break;
        }
        pthread_mutex_lock(&s->mu);
        s->n_requests++;
        if (s->hostile == SOCK_HOSTILE_EMPTY_IRQ && op == PSDRX_SOCK_OP_WAIT_IRQ) {
            s->n_waits++;
            out = ++s->irq_count;
        } else if (s->hostile == SOCK_HOSTILE_SCRATCH0 && op == PSDRX_SOCK_OP_READ32 &&
                   addr == PSDRX_SCRATCH_OFFSET) {
            out = 0;
        } else if (op == PSDRX_SOCK_OP_HELLO) {
            out = (uint32_t)s->hello_version;
        } else if (op == PSDRX_SOCK_OP_READ32 || op == PSDRX_SOCK_OP_WRITE32) {
            if ((addr & 3u) || addr >= 0x8000u) {
                st = PSDRX_SOCK_ST_SLVERR;
            } else if (op == PSDRX_SOCK_OP_READ32) {
                if (addr == PSDRX_TONE_RES_SEQ_OFFSET)
                    s->tone_unread = 0;
                if (addr == PSDRX_GOLD_RES_SEQ_OFFSET)
                    s->gold_unread = 0;
                if (addr == PSDRX_TONE_RES_SEQ_OFFSET)
                    memcpy(&s->regs[PSDRX_TONE_RES_BASE / 4], &s->pub[PSDRX_TONE_RES_BASE / 4],
                           PSDRX_TONE_RES_SIZE);
                if (addr == PSDRX_GOLD_RES_SEQ_OFFSET)
                    memcpy(&s->regs[PSDRX_GOLD_RES_BASE / 4], &s->pub[PSDRX_GOLD_RES_BASE / 4],
                           PSDRX_GOLD_RES_SIZE);
                out = s->regs[addr / 4];
            } else if (addr == PSDRX_FLAGS_OFFSET) {
                s->regs[addr / 4] &= ~data; /* W1C */
            } else if (addr == PSDRX_TONE_COMMIT_OFFSET && s->reject_commit) {
                s->regs[PSDRX_FLAGS_OFFSET / 4] |= PSDRX_FLAGS_CFG_ERR_MASK;
                s->regs[PSDRX_TONE_FLAGS_OFFSET / 4] = 1;
            } else if (addr == PSDRX_IRQ_STATUS_OFFSET) {
                s->regs[addr / 4] &= ~data; /* W1C */
                if (!s->regs[addr / 4])
                    s->irq_level = 0;
            } else {
                s->regs[addr / 4] = data;
            }
        } else if (op == PSDRX_SOCK_OP_WAIT_IRQ) {
            s->n_waits++;
            if (data > s->max_wait_ms)
                s->max_wait_ms = data;
            struct timespec ts;
            clock_gettime(CLOCK_REALTIME, &ts);
            ts.tv_sec += data / 1000;
            ts.tv_nsec += (long)(data % 1000) * 1000000L;
            if (ts.tv_nsec >= 1000000000L) {
                ts.tv_sec++;
                ts.tv_nsec -= 1000000000L;
            }
            while (!s->irq_level && !s->stop)
                if (pthread_cond_timedwait(&s->cv, &s->mu, &ts) == ETIMEDOUT)
                    break;
            if (!s->irq_level)
                st = PSDRX_SOCK_ST_TIMEOUT;
            out = s->irq_count;
        } else {
            st = PSDRX_SOCK_ST_BAD_REQUEST;
        }
        pthread_mutex_unlock(&s->mu);
        psdrx_sock_pack_resp(r, st, out);
        if (answer(s, fd, r, sizeof r) != 0)
            break;
    }
    close(fd);
}

static void *loop(void *arg)
{
    sock_server *s = arg;
    for (;;) {
        struct pollfd p = {.fd = s->lfd, .events = POLLIN};
        int r = poll(&p, 1, 50);
        pthread_mutex_lock(&s->mu);
        int stop = s->stop;
        pthread_mutex_unlock(&s->mu);
        if (stop)
            break;
        if (r <= 0)
            continue;
        int fd = accept(s->lfd, NULL, NULL);
        if (fd >= 0)
            serve(s, fd); /* one client at a time, like the co-simulation */
    }
    return NULL;
}

int sock_server_start(sock_server *s, const char *path)
{
    memset(s, 0, sizeof *s);
    pthread_mutex_init(&s->mu, NULL);
    pthread_cond_init(&s->cv, NULL);
    s->hello_version = 1;
    s->regs[PSDRX_MAGIC_OFFSET / 4] = PSDRX_MAGIC_VALUE;
    s->regs[PSDRX_VERSION_OFFSET / 4] = PSDRX_VERSION_MAJOR << 16 | PSDRX_VERSION_MINOR;
    if (!strcmp(path, "tcp:")) {
        /* TCP on a free loopback port; s->path becomes "tcp:127.0.0.1:PORT" (the sock: spec) */
        struct sockaddr_in sa = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
        socklen_t len = sizeof sa;
        s->lfd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (s->lfd < 0 || bind(s->lfd, (struct sockaddr *)&sa, sizeof sa) || listen(s->lfd, 4) ||
            getsockname(s->lfd, (struct sockaddr *)&sa, &len))
            return -1;
        snprintf(s->path, sizeof s->path, "tcp:127.0.0.1:%u", (unsigned)ntohs(sa.sin_port));
        return pthread_create(&s->th, NULL, loop, s);
    }
    snprintf(s->path, sizeof s->path, "%s", path);
    unlink(path);
    s->lfd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_un sa = {.sun_family = AF_UNIX};
    snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
    if (s->lfd < 0 || bind(s->lfd, (struct sockaddr *)&sa, sizeof sa) || listen(s->lfd, 4))
        return -1;
    return pthread_create(&s->th, NULL, loop, s);
}

void sock_server_raise(sock_server *s, unsigned n)
{
    pthread_mutex_lock(&s->mu);
    s->irq_count += n;
    s->irq_level = 1;
    s->regs[PSDRX_IRQ_STATUS_OFFSET / 4] |= PSDRX_IRQ_STATUS_TONE_MASK;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

void sock_server_stop(sock_server *s)
{
    pthread_mutex_lock(&s->mu);
    s->stop = 1;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
    pthread_join(s->th, NULL);
    close(s->lfd);
    unlink(s->path);
}

void sock_server_wait_idle(sock_server *s)
{
    for (int i = 0; i < 3000; i++) {
        pthread_mutex_lock(&s->mu);
        int busy = s->irq_level || s->tone_unread || s->gold_unread;
        pthread_mutex_unlock(&s->mu);
        if (!busy)
            return;
        usleep(1000);
    }
}

void sock_server_publish_tone(sock_server *s, uint32_t seq, const uint64_t *sumsq, unsigned n,
                              int no_wait)
{
    if (!no_wait)
        sock_server_wait_idle(s);
    pthread_mutex_lock(&s->mu);
    s->tone_unread = !no_wait;
    s->pub[PSDRX_TONE_RES_SEQ_OFFSET / 4] = seq;
    for (unsigned i = 0; i < n; i++) {
        s->pub[PSDRX_TONE_RES_SUMSQ_LO_OFFSET(i) / 4] = (uint32_t)sumsq[i];
        s->pub[PSDRX_TONE_RES_SUMSQ_HI_OFFSET(i) / 4] = (uint32_t)(sumsq[i] >> 32);
    }
    pthread_mutex_unlock(&s->mu);
    sock_server_raise(s, 1);
}

void sock_server_publish_gold(sock_server *s, uint32_t seq, const uint64_t *mag,
                              unsigned nslots, uint32_t det_bits)
{
    sock_server_wait_idle(s);
    pthread_mutex_lock(&s->mu);
    s->gold_unread = 1;
    s->pub[PSDRX_GOLD_RES_SEQ_OFFSET / 4] = seq;
    for (unsigned sl = 0; sl < nslots; sl++) {
        for (unsigned c = 0; c < 4; c++) {
            s->pub[PSDRX_GOLD_RES_SLOT_MAG_LO_OFFSET(sl, c) / 4] = (uint32_t)mag[sl * 4 + c];
            s->pub[PSDRX_GOLD_RES_SLOT_MAG_HI_OFFSET(sl, c) / 4] =
                (uint32_t)(mag[sl * 4 + c] >> 32);
        }
        s->pub[PSDRX_GOLD_RES_SLOT_DET_OFFSET(sl) / 4] =
            ((det_bits >> sl) & 1u) | PSDRX_GOLD_RES_SLOT_DET_ENABLED_MASK;
    }
    s->irq_count++;
    s->irq_level = 1;
    s->regs[PSDRX_IRQ_STATUS_OFFSET / 4] |= PSDRX_IRQ_STATUS_GOLD_MASK;
    pthread_cond_broadcast(&s->cv);
    pthread_mutex_unlock(&s->mu);
}

void sock_server_set_caps(sock_server *s, unsigned nbands, unsigned noise_band, unsigned nslots,
                          unsigned coefs_per_band)
{
    pthread_mutex_lock(&s->mu);
    s->regs[PSDRX_CAPS0_OFFSET / 4] = 4u | nbands << 8 | nslots << 16 | 12u << 24;
    /* as psdrx_core: SUMSQ 51, COEF 18, Gold magnitude 27 bits, replay 2^12 samples */
    s->regs[PSDRX_CAPS1_OFFSET / 4] = 51u | 18u << 8 | 27u << 16 | 12u << 24;
    s->regs[PSDRX_CAPS2_OFFSET / 4] = (noise_band & 1u) | coefs_per_band << 8 | 25u << 16;
    s->regs[PSDRX_CAPS3_OFFSET / 4] = 100u | 10u << 16; /* SPH 100, NMAX 10 */
    pthread_mutex_unlock(&s->mu);
}
