/* psdrx register access: backends uio, devmem, sock, replay (+ trace recording). */
#include "psdrx/regio.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <time.h>
#include <unistd.h>

#include "psdrx/sock_proto.h"
#include "psdrx_regs.h"

#define PSDRX_STR_(x) #x
#define PSDRX_STR(x) PSDRX_STR_(x)

/* wall-clock limit for one WAIT_IRQ answer (the simulated PL may be 1000x slower than real time) */
#define SOCK_WAIT_GUARD_MS (30 * 60 * 1000)

typedef enum { K_UIO, K_DEVMEM, K_SOCK, K_REPLAY } kind_t;

struct psdrx_dev {
    kind_t kind;
    char spec[256];
    char err[512];
    int fd;                 /* uio: mapped node; devmem: /dev/mem; sock: socket */
    int irq_fd;             /* uio: interrupt node (== fd unless overridden) */
    volatile uint32_t *regs;
    size_t size;
    void *map_base;
    size_t map_len;
    int have_count;
    uint32_t last_count;
    FILE *replay;
    unsigned long replay_line;
    FILE *record;
    int response_ms;        /* sock: limit for one response */
    volatile int *stop;     /* stop flag of the caller's signal handler (may be NULL) */
};

static const char *const dev_errs[] = {
    "ok", "bus error", "timeout", "I/O error", "unsupported", "replay mismatch",
    "replay trace exhausted", "protocol error", "MAGIC/VERSION mismatch", "bad argument",
    "interrupted (stop requested)", "device stuck (livelock bound)"};

const char *psdrx_dev_strerror(int code)
{
    if (code < 0 || (size_t)code >= sizeof dev_errs / sizeof dev_errs[0])
        return "unknown error";
    return dev_errs[code];
}

static int seterr(psdrx_dev *d, int code, const char *fmt, ...)
{
    va_list ap;
    int k = snprintf(d->err, sizeof d->err, "%s: ", d->spec);
    va_start(ap, fmt);
    if (k > 0 && (size_t)k < sizeof d->err)
        vsnprintf(d->err + k, sizeof d->err - (size_t)k, fmt, ap);
    va_end(ap);
    return code;
}

const char *psdrx_dev_error(const psdrx_dev *d) { return d ? d->err : "no device"; }

const char *psdrx_dev_kind(const psdrx_dev *d)
{
    static const char *const k[] = {"uio", "devmem", "sock", "replay"};
    return k[d->kind];
}

static long long now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* a poll of at most left ms: with a stop flag, in slices of STOP_SLICE_MS so that a signal
 * that arrived just before the poll (and so did not interrupt it) is still seen */
#define STOP_SLICE_MS 100
static int poll_slice(const psdrx_dev *d, long long left)
{
    return (int)(d->stop && left > STOP_SLICE_MS ? STOP_SLICE_MS : left);
}

/* ---------------- uio ---------------- */

static int read_small(const char *path, char *buf, size_t len)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    size_t n = fread(buf, 1, len - 1, f);
    fclose(f);
    buf[n] = '\0';
    while (n > 0 && (buf[n - 1] == '\n' || buf[n - 1] == ' '))
        buf[--n] = '\0';
    return 0;
}

static int open_uio(psdrx_dev *d, const char *name, const psdrx_dev_opts *o)
{
    const char *sys = o->uio_sysfs ? o->uio_sysfs : getenv("PSDRX_UIO_SYSFS");
    const char *dev = o->uio_dev ? o->uio_dev : getenv("PSDRX_UIO_DEV");
    if (!sys)
        sys = "/sys/class/uio";
    if (!dev)
        dev = "/dev";
    DIR *dir = opendir(sys);
    if (!dir)
        return seterr(d, PSDRX_DEV_E_IO, "cannot list %s: %s (is the UIO driver loaded?)", sys,
                      strerror(errno));
    struct dirent *e;
    char found[256] = "", path[1024], buf[128];
    while ((e = readdir(dir)) != NULL) {
        if (strncmp(e->d_name, "uio", 3) != 0)
            continue;
        snprintf(path, sizeof path, "%s/%s/name", sys, e->d_name);
        if (read_small(path, buf, sizeof buf) == 0 && strcmp(buf, name) == 0) {
            snprintf(found, sizeof found, "%s", e->d_name);
            break;
        }
    }
    closedir(dir);
    if (!found[0])
        return seterr(d, PSDRX_DEV_E_IO,
                      "no UIO device named \"%s\" in %s (device-tree overlay loaded? "
                      "uio_pdrv_genirq.of_id=generic-uio?)",
                      name, sys);
    snprintf(path, sizeof path, "%s/%s/maps/map0/size", sys, found);
    if (read_small(path, buf, sizeof buf) != 0)
        return seterr(d, PSDRX_DEV_E_IO, "cannot read %s", path);
    char *end;
    unsigned long long sz = strtoull(buf, &end, 0);
    if (end == buf || sz < 4 || sz > (1ull << 30))
        return seterr(d, PSDRX_DEV_E_IO, "bad map size \"%s\" in %s", buf, path);
    snprintf(path, sizeof path, "%s/%s", dev, found);
    d->fd = open(path, O_RDWR | O_CLOEXEC);
    if (d->fd < 0)
        return seterr(d, PSDRX_DEV_E_IO, "cannot open %s: %s", path, strerror(errno));
    void *m = mmap(NULL, (size_t)sz, PROT_READ | PROT_WRITE, MAP_SHARED, d->fd, 0);
    if (m == MAP_FAILED)
        return seterr(d, PSDRX_DEV_E_IO, "mmap of %s (%llu bytes) failed: %s", path, sz,
                      strerror(errno));
    d->map_base = m;
    d->map_len = (size_t)sz;
    d->regs = m;
    d->size = (size_t)sz;
    if (o->uio_irq_node) {
        d->irq_fd = open(o->uio_irq_node, O_RDWR | O_CLOEXEC);
        if (d->irq_fd < 0)
            return seterr(d, PSDRX_DEV_E_IO, "cannot open %s: %s", o->uio_irq_node,
                          strerror(errno));
    } else {
        d->irq_fd = d->fd;
    }
    return PSDRX_DEV_OK;
}

static int uio_wait(psdrx_dev *d, int timeout_ms, uint32_t *count)
{
    uint32_t one = 1;
    if (write(d->irq_fd, &one, sizeof one) != (ssize_t)sizeof one)
        return seterr(d, PSDRX_DEV_E_IO, "re-enabling the interrupt failed: %s",
                      strerror(errno));
    struct pollfd p = {.fd = d->irq_fd, .events = POLLIN};
    const long long deadline = now_ms() + timeout_ms;
    int r;
    /* a signal (SIGINT/SIGTERM) ends the wait so that the caller can stop; without a stop
     * request it counts as a timeout slice (the caller checks the PL and waits again) */
    for (;;) {
        long long left = deadline - now_ms();
        r = poll(&p, 1, poll_slice(d, left > 0 ? left : 0));
        if (d->stop && *d->stop)
            return seterr(d, PSDRX_DEV_E_INTR, "stop requested (signal)");
        if (r != 0 || left <= STOP_SLICE_MS || !d->stop)
            break;
    }
    if (r < 0 && errno == EINTR)
        return seterr(d, PSDRX_DEV_E_TIMEOUT, "wait interrupted by a signal");
    if (r < 0)
        return seterr(d, PSDRX_DEV_E_IO, "poll: %s", strerror(errno));
    if (r == 0)
        return seterr(d, PSDRX_DEV_E_TIMEOUT, "no interrupt within %d ms", timeout_ms);
    uint32_t c;
    ssize_t n = read(d->irq_fd, &c, sizeof c);
    if (n != (ssize_t)sizeof c)
        return seterr(d, PSDRX_DEV_E_IO, "interrupt read returned %zd bytes (need 4)%s%s", n,
                      n < 0 ? ": " : "", n < 0 ? strerror(errno) : "");
    *count = c;
    return PSDRX_DEV_OK;
}

/* ---------------- devmem ---------------- */

static int open_devmem(psdrx_dev *d, const char *addr_s, const psdrx_dev_opts *o)
{
    if (!o->allow_devmem)
        return seterr(d, PSDRX_DEV_E_ARG,
                      "devmem access is opt-in (--allow-devmem): it bypasses the kernel and "
                      "can hang the bus; prefer uio:NAME");
    char *end;
    unsigned long long addr = strtoull(addr_s, &end, 0);
    if (end == addr_s || *end)
        return seterr(d, PSDRX_DEV_E_ARG, "bad physical address \"%s\"", addr_s);
    long pg = sysconf(_SC_PAGESIZE);
    if (pg <= 0)
        pg = 4096;
    size_t size = o->devmem_size ? o->devmem_size : PSDRX_MAP_SIZE;
    unsigned long long base = addr & ~(unsigned long long)(pg - 1);
    size_t delta = (size_t)(addr - base);
    const char *path = o->devmem_path ? o->devmem_path : "/dev/mem";
    d->fd = open(path, O_RDWR | O_SYNC | O_CLOEXEC);
    if (d->fd < 0)
        return seterr(d, PSDRX_DEV_E_IO, "cannot open %s: %s", path, strerror(errno));
    void *m = mmap(NULL, size + delta, PROT_READ | PROT_WRITE, MAP_SHARED, d->fd, (off_t)base);
    if (m == MAP_FAILED)
        return seterr(d, PSDRX_DEV_E_IO, "mmap of %s at 0x%llx failed: %s", path, base,
                      strerror(errno));
    d->map_base = m;
    d->map_len = size + delta;
    d->regs = (volatile uint32_t *)((char *)m + delta);
    d->size = size;
    return PSDRX_DEV_OK;
}

/* ---------------- sock ---------------- */

/* One request and its 8-byte response within wait_ms in total (one deadline for the whole
 * response, however the server splits it). A signal with the stop flag set ends it. */
static int sock_xfer(psdrx_dev *d, uint32_t op, uint32_t addr, uint32_t data, int wait_ms,
                     int32_t *status, uint32_t *rdata)
{
    unsigned char q[PSDRX_SOCK_REQ_BYTES], r[PSDRX_SOCK_RESP_BYTES];
    psdrx_sock_pack_req(q, op, addr, data);
    const long long deadline = now_ms() + wait_ms;
    if (d->stop && *d->stop)
        return seterr(d, PSDRX_DEV_E_INTR, "stop requested (signal)");
    size_t off = 0;
    while (off < sizeof q) {
        ssize_t n = send(d->fd, q + off, sizeof q - off, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) {
            if (d->stop && *d->stop)
                return seterr(d, PSDRX_DEV_E_INTR, "stop requested (signal) while sending");
            long long left = deadline - now_ms();
            if (left <= 0)
                return seterr(d, PSDRX_DEV_E_IO, "the simulator takes no request within %d ms",
                              wait_ms);
            struct pollfd p = {.fd = d->fd, .events = POLLOUT};
            (void)poll(&p, 1, poll_slice(d, left));
            continue;
        }
        if (n <= 0)
            return seterr(d, PSDRX_DEV_E_IO, "send: %s", n < 0 ? strerror(errno) : "closed");
        off += (size_t)n;
    }
    off = 0;
    while (off < sizeof r) {
        long long left = deadline - now_ms();
        if (left <= 0)
            return seterr(d, PSDRX_DEV_E_IO,
                          "no complete response from the simulator within %d ms (%zu of %d "
                          "bytes)",
                          wait_ms, off, PSDRX_SOCK_RESP_BYTES);
        struct pollfd p = {.fd = d->fd, .events = POLLIN};
        int pr = poll(&p, 1, poll_slice(d, left));
        if (d->stop && *d->stop)
            return seterr(d, PSDRX_DEV_E_INTR, "stop requested (signal)");
        if (pr < 0 && errno == EINTR)
            continue;
        if (pr < 0)
            return seterr(d, PSDRX_DEV_E_IO, "poll: %s", strerror(errno));
        if (pr == 0)
            continue; /* the deadline check above ends it */
        ssize_t n = recv(d->fd, r + off, sizeof r - off, MSG_DONTWAIT);
        if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK))
            continue;
        if (n <= 0)
            return seterr(d, PSDRX_DEV_E_IO, "recv: %s",
                          n < 0 ? strerror(errno) : "connection closed by the simulator");
        off += (size_t)n;
    }
    *status = (int32_t)psdrx_sock_get32(r + PSDRX_SOCK_RESP_STATUS);
    *rdata = psdrx_sock_get32(r + PSDRX_SOCK_RESP_DATA);
    return PSDRX_DEV_OK;
}

static int sock_status(psdrx_dev *d, int32_t st, const char *what, uint32_t addr)
{
    switch (st) {
    case PSDRX_SOCK_ST_OK: return PSDRX_DEV_OK;
    case PSDRX_SOCK_ST_SLVERR:
        return seterr(d, PSDRX_DEV_E_BUS, "%s 0x%04x: SLVERR (unmapped address)", what, addr);
    case PSDRX_SOCK_ST_TIMEOUT: return seterr(d, PSDRX_DEV_E_TIMEOUT, "%s: timeout", what);
    case PSDRX_SOCK_ST_BAD_REQUEST:
        return seterr(d, PSDRX_DEV_E_PROTO, "%s 0x%04x: simulator says BAD_REQUEST", what, addr);
    case PSDRX_SOCK_ST_END:
        return seterr(d, PSDRX_DEV_E_EOF, "%s: the simulated PL's sample record ended", what);
    default: return seterr(d, PSDRX_DEV_E_PROTO, "%s: unknown status %d", what, (int)st);
    }
}

/* d->fd: a stream socket of family connected to sa; peer names it in the message */
static int connect_stream(psdrx_dev *d, int family, const struct sockaddr *sa, socklen_t len,
                          const char *peer)
{
    d->fd = socket(family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (d->fd < 0)
        return seterr(d, PSDRX_DEV_E_IO, "socket: %s", strerror(errno));
    if (connect(d->fd, sa, len) != 0)
        return seterr(d, PSDRX_DEV_E_IO, "cannot connect to %s: %s (is the co-simulation "
                                         "running?)",
                      peer, strerror(errno));
    return PSDRX_DEV_OK;
}

/* sock:tcp:ADDR:PORT: a numeric IPv4 address and a port 1..65535 */
static int connect_tcp(psdrx_dev *d, const char *hostport)
{
    char host[64];
    const char *colon = strrchr(hostport, ':');
    char *end = NULL;
    unsigned long port = colon ? strtoul(colon + 1, &end, 10) : 0;
    struct sockaddr_in sa = {.sin_family = AF_INET};
    if (!colon || (size_t)(colon - hostport) >= sizeof host || !end || *end || colon[1] < '0' ||
        colon[1] > '9' || port == 0 || port > 65535)
        return seterr(d, PSDRX_DEV_E_ARG, "sock:tcp: needs ADDR:PORT (numeric IPv4 address, port "
                                          "1..65535), got \"%s\"", hostport);
    memcpy(host, hostport, (size_t)(colon - hostport));
    host[colon - hostport] = '\0';
    if (inet_pton(AF_INET, host, &sa.sin_addr) != 1)
        return seterr(d, PSDRX_DEV_E_ARG, "sock:tcp: \"%s\" is not a numeric IPv4 address", host);
    sa.sin_port = htons((uint16_t)port);
    char peer[256];
    snprintf(peer, sizeof peer, "tcp:%.200s", hostport);
    int rc = connect_stream(d, AF_INET, (const struct sockaddr *)&sa, sizeof sa, peer);
    if (rc)
        return rc;
    /* one small request at a time, each waiting for its response: no Nagle delay */
    int one = 1;
    setsockopt(d->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return PSDRX_DEV_OK;
}

static int connect_unix(psdrx_dev *d, const char *path)
{
    struct sockaddr_un sa = {.sun_family = AF_UNIX};
    if (strlen(path) >= sizeof sa.sun_path)
        return seterr(d, PSDRX_DEV_E_ARG, "socket path too long");
    strcpy(sa.sun_path, path);
    return connect_stream(d, AF_UNIX, (const struct sockaddr *)&sa, sizeof sa, path);
}

/* sock:PATH (UNIX socket) or sock:tcp:ADDR:PORT; then the HELLO handshake */
static int open_sock(psdrx_dev *d, const char *path)
{
    int crc = !strncmp(path, "tcp:", 4) ? connect_tcp(d, path + 4) : connect_unix(d, path);
    if (crc)
        return crc;
    int32_t st;
    uint32_t ver;
    int rc = sock_xfer(d, PSDRX_SOCK_OP_HELLO, 0, PSDRX_SOCK_PROTO_VERSION, d->response_ms, &st,
                       &ver);
    if (rc)
        return rc;
    if (st != PSDRX_SOCK_ST_OK || ver != PSDRX_SOCK_PROTO_VERSION)
        return seterr(d, PSDRX_DEV_E_PROTO,
                      "HELLO: status %d, protocol version %u (this program speaks %u)", (int)st,
                      ver, PSDRX_SOCK_PROTO_VERSION);
    return PSDRX_DEV_OK;
}

/* ---------------- replay / record ---------------- */

/* one trace line into line (NUL-terminated, newline dropped): 1, 0 at the end of the trace,
 * -1 (error set) for a line over PSDRX_REPLAY_LINE_MAX characters or with a NUL byte */
static int replay_getline(psdrx_dev *d, char *line, size_t size)
{
    size_t n = 0;
    int ch;
    while ((ch = getc(d->replay)) != EOF && ch != '\n') {
        if (ch == '\0' || n + 1 >= size) {
            seterr(d, PSDRX_DEV_E_REPLAY, "trace line %lu: %s", d->replay_line + 1,
                   ch == '\0' ? "contains a NUL byte"
                              : "longer than " PSDRX_STR(PSDRX_REPLAY_LINE_MAX) " characters");
            return -1;
        }
        line[n++] = (char)ch;
    }
    line[n] = '\0';
    if (ch == EOF && n == 0)
        return 0;
    d->replay_line++;
    return 1;
}

/* one trace line: R addr data | W addr data | I count | T */
typedef struct {
    char op;
    uint32_t a, x;
} trace_line;

/* next non-comment line of the trace into *t */
static int replay_next(psdrx_dev *d, trace_line *t)
{
    char line[PSDRX_REPLAY_LINE_MAX + 1];
    int got;
    while ((got = replay_getline(d, line, sizeof line)) > 0) {
        char *p = line;
        while (*p == ' ' || *p == '\t' || *p == '\r')
            p++;
        if (*p == '#' || *p == '\0')
            continue;
        unsigned long long x = 0, y = 0;
        char c;
        int n = sscanf(p, "%c %llx %llx", &c, &x, &y);
        if (n < 1 || (c != 'R' && c != 'W' && c != 'I' && c != 'T') ||
            ((c == 'R' || c == 'W') && n != 3) || (c == 'I' && n < 2) || x > 0xffffffffULL ||
            y > 0xffffffffULL)
            return seterr(d, PSDRX_DEV_E_REPLAY, "trace line %lu: malformed \"%.40s\"",
                          d->replay_line, p);
        t->op = c;
        t->a = (uint32_t)x;
        t->x = (uint32_t)y;
        return PSDRX_DEV_OK;
    }
    if (got < 0)
        return PSDRX_DEV_E_REPLAY;
    return seterr(d, PSDRX_DEV_E_EOF, "trace exhausted after line %lu", d->replay_line);
}

static void rec(psdrx_dev *d, const char *fmt, ...)
{
    if (!d->record)
        return;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(d->record, fmt, ap);
    va_end(ap);
}

/* ---------------- API ---------------- */

static int check_off(psdrx_dev *d, uint32_t off, const char *what)
{
    if ((off & 3u) || (size_t)off + 4 > d->size)
        return seterr(d, PSDRX_DEV_E_BUS, "%s at offset 0x%x: outside the %zu-byte map or "
                                          "unaligned",
                      what, off, d->size);
    return PSDRX_DEV_OK;
}

/* One 32-bit register access through any backend: a write of val, or a read into *out.
 * Recorded to the trace (R/W lines) when it succeeds. */
static int reg_access(psdrx_dev *d, int write, uint32_t off, uint32_t val, uint32_t *out)
{
    int rc;
    uint32_t v = write ? val : 0;
    switch (d->kind) {
    case K_UIO:
    case K_DEVMEM:
        if ((rc = check_off(d, off, write ? "write" : "read")))
            return rc;
        if (write)
            d->regs[off / 4] = val;
        else
            v = d->regs[off / 4];
        break;
    case K_SOCK: {
        int32_t st;
        uint32_t got;
        if ((rc = sock_xfer(d, write ? PSDRX_SOCK_OP_WRITE32 : PSDRX_SOCK_OP_READ32, off,
                            write ? val : 0, d->response_ms, &st, &got)) ||
            (rc = sock_status(d, st, write ? "WRITE32" : "READ32", off)))
            return rc;
        if (!write)
            v = got;
        break;
    }
    case K_REPLAY: {
        trace_line t = {0, 0, 0};
        if ((rc = replay_next(d, &t)))
            return rc;
        if (write && (t.op != 'W' || t.a != off || t.x != val))
            return seterr(d, PSDRX_DEV_E_REPLAY,
                          "trace line %lu: program writes 0x%08x to 0x%04x, trace has %c "
                          "0x%04x 0x%08x",
                          d->replay_line, val, off, t.op, t.a, t.x);
        if (!write && (t.op != 'R' || t.a != off))
            return seterr(d, PSDRX_DEV_E_REPLAY,
                          "trace line %lu: program reads 0x%04x, trace has %c 0x%04x",
                          d->replay_line, off, t.op, t.a);
        if (!write)
            v = t.x;
        break;
    }
    }
    rec(d, "%c 0x%04x 0x%08x\n", write ? 'W' : 'R', off, v);
    if (out)
        *out = v;
    return PSDRX_DEV_OK;
}

int psdrx_dev_read32(psdrx_dev *d, uint32_t off, uint32_t *val)
{
    return reg_access(d, 0, off, 0, val);
}

int psdrx_dev_write32(psdrx_dev *d, uint32_t off, uint32_t val)
{
    return reg_access(d, 1, off, val, NULL);
}

int psdrx_dev_wait_irq(psdrx_dev *d, int timeout_ms, uint32_t *count, uint32_t *missed)
{
    int rc;
    uint32_t c = 0;
    switch (d->kind) {
    case K_UIO:
        rc = uio_wait(d, timeout_ms, &c);
        break;
    case K_DEVMEM:
        return seterr(d, PSDRX_DEV_E_UNSUPPORTED, "no interrupt on devmem (poll instead)");
    case K_SOCK: {
        int32_t st;
        /* The server counts the timeout in PL (simulated) time, which runs far slower than
         * real time: the wall-clock guard only catches a server that hangs. */
        rc = sock_xfer(d, PSDRX_SOCK_OP_WAIT_IRQ, 0, (uint32_t)timeout_ms, SOCK_WAIT_GUARD_MS,
                       &st, &c);
        if (rc == PSDRX_DEV_OK && st == PSDRX_SOCK_ST_TIMEOUT)
            rc = seterr(d, PSDRX_DEV_E_TIMEOUT, "no interrupt within %d ms", timeout_ms);
        else if (rc == PSDRX_DEV_OK)
            rc = sock_status(d, st, "WAIT_IRQ", 0);
        break;
    }
    case K_REPLAY: {
        trace_line t = {0, 0, 0};
        if ((rc = replay_next(d, &t)))
            return rc;
        if (t.op == 'T')
            rc = seterr(d, PSDRX_DEV_E_TIMEOUT, "no interrupt within %d ms (trace)", timeout_ms);
        else if (t.op != 'I')
            return seterr(d, PSDRX_DEV_E_REPLAY,
                          "trace line %lu: program waits for the interrupt, trace has %c 0x%04x",
                          d->replay_line, t.op, t.a);
        else
            c = t.a;
        break;
    }
    default:
        rc = PSDRX_DEV_E_ARG;
    }
    if (rc == PSDRX_DEV_E_TIMEOUT) {
        rec(d, "T\n");
        return rc;
    }
    if (rc)
        return rc;
    rec(d, "I 0x%08x\n", c);
    uint32_t m = 0;
    if (d->have_count && c - d->last_count > 1u)
        m = c - d->last_count - 1u;
    d->have_count = 1;
    d->last_count = c;
    if (count)
        *count = c;
    if (missed)
        *missed = m;
    return PSDRX_DEV_OK;
}

void psdrx_dev_close(psdrx_dev *d)
{
    if (!d)
        return;
    if (d->map_base)
        munmap(d->map_base, d->map_len);
    if (d->irq_fd >= 0 && d->irq_fd != d->fd)
        close(d->irq_fd);
    if (d->fd >= 0)
        close(d->fd);
    if (d->replay)
        fclose(d->replay);
    if (d->record)
        fclose(d->record);
    free(d);
}

int psdrx_dev_open(const char *spec, const psdrx_dev_opts *opts, psdrx_dev **out, char *err,
                   size_t errlen)
{
    static const psdrx_dev_opts defaults;
    const psdrx_dev_opts *o = opts ? opts : &defaults;
    *out = NULL;
    psdrx_dev *d = calloc(1, sizeof *d);
    if (!d) {
        snprintf(err, errlen, "%s: out of memory", spec);
        return PSDRX_DEV_E_IO;
    }
    d->fd = d->irq_fd = -1;
    d->response_ms = o->sock_response_ms > 0 ? o->sock_response_ms : PSDRX_SOCK_RESPONSE_MS;
    d->stop = o->stop;
    snprintf(d->spec, sizeof d->spec, "%s", spec);
    const char *colon = strchr(spec, ':');
    const char *arg = colon ? colon + 1 : "";
    int rc;
    if (!colon || !*arg)
        rc = seterr(d, PSDRX_DEV_E_ARG, "device must be uio:NAME, devmem:ADDR, sock:PATH, "
                                        "sock:tcp:ADDR:PORT or "
                                        "replay:FILE");
    else if (!strncmp(spec, "uio:", 4))
        d->kind = K_UIO, rc = open_uio(d, arg, o);
    else if (!strncmp(spec, "devmem:", 7))
        d->kind = K_DEVMEM, rc = open_devmem(d, arg, o);
    else if (!strncmp(spec, "sock:", 5))
        d->kind = K_SOCK, rc = open_sock(d, arg);
    else if (!strncmp(spec, "replay:", 7)) {
        d->kind = K_REPLAY;
        d->replay = fopen(arg, "r");
        rc = d->replay ? PSDRX_DEV_OK
                       : seterr(d, PSDRX_DEV_E_IO, "cannot open trace: %s", strerror(errno));
    } else
        rc = seterr(d, PSDRX_DEV_E_ARG, "unknown backend (uio:, devmem:, sock:, replay:)");
    if (rc == PSDRX_DEV_OK && o->record_path) {
        d->record = fopen(o->record_path, "w");
        if (!d->record)
            rc = seterr(d, PSDRX_DEV_E_IO, "cannot create trace %s: %s", o->record_path,
                        strerror(errno));
        else
            fprintf(d->record, "# psdrx register trace v1 (R addr data | W addr data | I count "
                               "| T)\n");
    }
    if (rc == PSDRX_DEV_OK && !o->no_id_check) {
        uint32_t magic = 0, ver = 0;
        if ((rc = psdrx_dev_read32(d, PSDRX_MAGIC_OFFSET, &magic)) == PSDRX_DEV_OK &&
            (rc = psdrx_dev_read32(d, PSDRX_VERSION_OFFSET, &ver)) == PSDRX_DEV_OK) {
            if (magic != PSDRX_MAGIC_VALUE)
                rc = seterr(d, PSDRX_DEV_E_ID,
                            "MAGIC is 0x%08x, expected 0x%08x (\"PSDR\"): not a psdrx PL "
                            "(wrong bitstream or address?)",
                            magic, PSDRX_MAGIC_VALUE);
            else if ((ver >> 16) != PSDRX_VERSION_MAJOR)
                rc = seterr(d, PSDRX_DEV_E_ID,
                            "VERSION is %u.%u, this program needs major %u (rebuild the "
                            "bitstream or the app)",
                            ver >> 16, ver & 0xffffu, PSDRX_VERSION_MAJOR);
        }
    }
    if (rc != PSDRX_DEV_OK) {
        snprintf(err, errlen, "%s", d->err);
        psdrx_dev_close(d);
        return rc;
    }
    d->err[0] = '\0';
    *out = d;
    return PSDRX_DEV_OK;
}
