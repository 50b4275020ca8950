/* psdrx run / probe: talk to the PL through a register backend. */
#include <errno.h>
#include <netdb.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include "cli.h"
#include "psdrx/config.h"
#include "psdrx/mqtt_out.h"
#include "psdrx/records.h"
#include "psdrx/regio.h"
#include "psdrx/run.h"
#include "psdrx_regs.h"

/* option ranges (docs/app.md) */
#define PSDRX_RUN_MAX_COUNT 1000000000000ULL  /* result sets (32 years at 1 kHz) */
#define PSDRX_RUN_MAX_TIMEOUT_MS 86400000ULL  /* one day */

/* the one global: the stop request of the SIGINT/SIGTERM handler */
static volatile int g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* Output: every line gets the next "seq" (1, 2, ... per run; every receiver gets every line,
 * so a gap in seq at a receiver is a lost line). Lines are collected per result set and leave
 * together when the set's last line is emitted (and at exit): one write to the file / stdout
 * and one sendmmsg of one datagram per line to UDP, at most RUN_BATCH_LINES lines per batch. */
#define RUN_BATCH_LINES 64
#define RUN_BATCH_BYTES (RUN_BATCH_LINES * PSDRX_REC_LINE_MAX)

typedef struct {
    FILE *out;
    int udp;
    int err;
    int raw, csv;
    psdrx_mqtt *mqtt;               /* --mqtt / output.mqtt (docs/site.md), or NULL */
    const psdrx_run_stats *st;
    unsigned long long seq;
    char buf[RUN_BATCH_BYTES];
    size_t len;
    size_t off[RUN_BATCH_LINES + 1]; /* line k is buf[off[k] .. off[k + 1]) */
    unsigned n;
    unsigned long long udp_errors;
} emit_ctx;

/* write the collected lines: one write to the output, one sendmmsg to UDP */
static int flush_batch(emit_ctx *c)
{
    if (c->n == 0)
        return 0;
    if (c->out && !c->err &&
        (fwrite(c->buf, 1, c->len, c->out) != c->len || fflush(c->out) != 0)) {
        fprintf(stderr, "psdrx run: write error: %s\n", strerror(errno));
        c->err = 1;
    }
    if (c->udp >= 0) {
        struct mmsghdr msg[RUN_BATCH_LINES];
        struct iovec iov[RUN_BATCH_LINES];
        for (unsigned k = 0; k < c->n; k++) {
            iov[k] = (struct iovec){c->buf + c->off[k], c->off[k + 1] - c->off[k]};
            msg[k] = (struct mmsghdr){.msg_hdr = {.msg_iov = &iov[k], .msg_iovlen = 1}};
        }
        unsigned sent = 0;
        int refused = 0;
        while (sent < c->n) {
            int r = sendmmsg(c->udp, msg + sent, c->n - sent, 0);
            /* ECONNREFUSED reports an earlier datagram's ICMP (no receiver then): once more */
            if (r < 0 && (errno == EINTR || (errno == ECONNREFUSED && !refused++)))
                continue;
            if (r <= 0) {
                /* the datagrams are lost (their seq values are missing at the receiver) */
                if (errno != ECONNREFUSED && c->udp_errors++ < 10)
                    fprintf(stderr, "psdrx run: UDP send: %s\n", strerror(errno));
                break;
            }
            sent += (unsigned)r;
        }
    }
    c->n = 0;
    c->len = 0;
    c->off[0] = 0;
    return c->err;
}

/* One output line per agent and result set (and one per PL restart, without agent).
 * Positions mode: the `psdrx solve` format (adc_saturated carries the position like ok).
 * Raw mode: {"seq", "set", "t", "wall", "agent", "v"} for lines with amplitudes (ok,
 * adc_saturated and the solver statuses) plus "status" unless ok; no_signal, not_detected and
 * pl_restart give the status without "v". CSV: the same fields as columns. */
static int emit_line(void *vctx, const psdrx_emit_line *e)
{
    emit_ctx *c = vctx;
    psdrx_record rec = {.t = e->t, .agent = e->agent, .has_t = 1,
                        .has_agent = e->agent != PSDRX_RUN_NO_AGENT,
                        .no_agent = e->agent == PSDRX_RUN_NO_AGENT, .seq = ++c->seq,
                        .set = e->set, .wall = e->wall, .has_seq = 1, .has_set = 1,
                        .has_wall = 1, .dt = e->dt, .has_dt = e->has_dt};
    int sat = strcmp(e->status, "adc_saturated") == 0, ok = strcmp(e->status, "ok") == 0;
    /* amplitudes on raw lines: all but no_signal (not_detected and pl_restart have none) */
    const double *v = c->raw && strcmp(e->status, "no_signal") != 0 ? e->v : NULL;
    const psdrx_position *pos = ok || sat ? e->pos : NULL;
    if (c->len + PSDRX_REC_LINE_MAX > sizeof c->buf || c->n == RUN_BATCH_LINES)
        flush_batch(c);
    char *at = c->buf + c->len;
    size_t room = sizeof c->buf - c->len, n;
    if (c->csv)
        n = psdrx_format_csv(at, room, &rec, e->status, pos, v, c->raw);
    else if (c->raw)
        n = psdrx_format_raw(at, room, &rec, e->status, v);
    else
        n = psdrx_format_result(at, room, &rec, e->status, pos);
    if (n == 0) {
        fprintf(stderr, "psdrx run: cannot format the line of status \"%s\"\n", e->status);
        c->err = 1;
        return 1;
    }
    if (c->mqtt) {
        /* one message per result set; never blocks (the library's thread does the I/O) */
        psdrx_mqtt_add(c->mqtt, e->t, e->agent, rec.has_agent, at, n, e->v);
        psdrx_mqtt_status(c->mqtt, c->st->snapshots, c->st->positions, c->st->lost_sets,
                          c->st->restarts);
    }
    c->len += n;
    c->off[++c->n] = c->len;
    if (e->last && flush_batch(c))
        return 1;
    return c->err;
}

static int open_udp(const char *hostport)
{
    char host[256];
    const char *colon = strrchr(hostport, ':');
    if (!colon || colon == hostport || !colon[1] || (size_t)(colon - hostport) >= sizeof host) {
        fprintf(stderr, "psdrx run: --udp needs HOST:PORT, got \"%s\"\n", hostport);
        return -2;
    }
    memcpy(host, hostport, (size_t)(colon - hostport));
    host[colon - hostport] = '\0';
    /* numeric addresses first: no NSS needed (the static ARM binary cannot load the board's
       NSS modules reliably); host names fall back to the resolver */
    struct addrinfo hints = {.ai_family = AF_UNSPEC, .ai_socktype = SOCK_DGRAM,
                             .ai_flags = AI_NUMERICHOST | AI_NUMERICSERV}, *res;
    int rc = getaddrinfo(host, colon + 1, &hints, &res);
    if (rc == EAI_NONAME) {
        hints.ai_flags = AI_NUMERICSERV;
        rc = getaddrinfo(host, colon + 1, &hints, &res);
    }
    if (rc) {
        fprintf(stderr, "psdrx run: --udp %s: %s\n", hostport, gai_strerror(rc));
        return -2;
    }
    int fd = socket(res->ai_family, res->ai_socktype | SOCK_CLOEXEC, res->ai_protocol);
    if (fd < 0 || connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
        fprintf(stderr, "psdrx run: --udp %s: %s\n", hostport, strerror(errno));
        if (fd >= 0)
            close(fd);
        fd = -2;
    }
    freeaddrinfo(res);
    return fd;
}

/* --mqtt URL or output.mqtt: the MQTT output with the receiver's identity (docs/site.md) */
typedef struct {
    const char *url, *user, *password_file, *cafile, *receiver_id;
} mqtt_args;

static int open_mqtt(const mqtt_args *a, const psdrx_config *cfg, const char *cfg_path,
                     psdrx_dev *d, const psdrx_pl_caps *caps, psdrx_mqtt **out)
{
    const psdrx_output_config *oc = &cfg->output;
    psdrx_mqtt_opts mo = {.url = a->url ? a->url : oc->mqtt,
                          .receiver_id = a->receiver_id ? a->receiver_id : oc->receiver_id,
                          .username = a->user,
                          .cafile = a->cafile ? a->cafile : (oc->mqtt_cafile[0] ? oc->mqtt_cafile : NULL),
                          .config_digest = psdrx_fnv1a64_file(cfg_path),
                          /* a tone position is the window's mean, a Gold position the
                           * period's: the fusion dates it at their centre */
                          .span_s = {cfg->run.window_ms * 1e-3,
                                     psdrx_gold_period_s(cfg->run.gold_n, caps->gold_sph)}};
    char pw[256] = "", err[640];
    char host[PSDRX_MQTT_MAX_ID + 1] = "";
    *out = NULL;
    if (!mo.url[0])
        return 0;
    if (!mo.receiver_id[0]) {
        /* default id: the host name (up to its first dot) */
        gethostname(host, sizeof host - 1);
        host[strcspn(host, ".")] = '\0';
        mo.receiver_id = host;
    }
    if (a->password_file) {
        FILE *f = fopen(a->password_file, "r");
        if (!f || !fgets(pw, sizeof pw, f)) {
            fprintf(stderr, "psdrx run: --mqtt-password-file %s: cannot read a line\n",
                    a->password_file);
            if (f)
                fclose(f);
            return PSDRX_EXIT_USAGE;
        }
        fclose(f);
        pw[strcspn(pw, "\r\n")] = '\0';
        mo.password = pw;
    }
    for (int c = 0; c < PSDRX_NCH; c++)
        mo.amp_sigma[c] = oc->amp_sigma[c] > 0 ? oc->amp_sigma[c] : cfg->model.elec.noise_floor[c];
    psdrx_dev_read32(d, PSDRX_MAGIC_OFFSET, &mo.pl_magic);
    psdrx_dev_read32(d, PSDRX_VERSION_OFFSET, &mo.pl_version);
    if (psdrx_mqtt_open(&mo, &cfg->model, &cfg->run, out, err, sizeof err)) {
        fprintf(stderr, "psdrx run: %s\n", err);
        return PSDRX_EXIT_USAGE;
    }
    return 0;
}

static void run_usage(FILE *o)
{
    fprintf(o,
            "usage: psdrx run --device SPEC --config CONFIG.json [--output FILE|-] "
            "[--udp HOST:PORT]\n"
            "                 [--count N] [--timeout-ms MS] [--no-configure] [--record TRACE]\n"
            "                 [--allow-devmem] [--raw] [--format json|csv]\n"
            "                 [--mqtt URL [--receiver-id ID]\n"
            "                 [--mqtt-user U] [--mqtt-password-file F] [--mqtt-cafile CA]]\n"
            "\n"
            "Configures the PL from the config's \"run\" section (tone window/hop and band\n"
            "coefficients, Gold family, slots, codes and thresholds), enables the result\n"
            "interrupts, then for every result set: waits for the interrupt (missed interrupts\n"
            "are reported), reads the snapshot (SEQ first; lost sets are reported), computes\n"
            "every agent's position and writes one JSON line per agent and set, the same\n"
            "format as `psdrx solve` plus \"seq\" (line number 1, 2, ...: a gap is a lost line),\n"
            "\"set\" (result set number), one \"t\" per set (PL time in s) and \"wall\" (the\n"
            "system clock when the set was read, s since 1970). Fault statuses\n"
            "(docs/faults.md): no_signal (tone below run.min_snr_db over its noise floor),\n"
            "not_detected (Gold), adc_saturated (position computed, window may hold clipped\n"
            "samples), pl_restart (one line without \"agent\"; the PL is reprogrammed).\n"
            "The lines of a set leave together (one write, one sendmmsg) when its last agent\n"
            "is done, and at exit.\n"
            "\n"
            "  -d, --device SPEC    uio:NAME (board, e.g. uio:psdrx), sock:PATH or\n"
            "                       sock:tcp:ADDR:PORT (co-simulation), replay:TRACE (recorded\n"
            "                       session), devmem:ADDR (opt-in)\n"
            "  -c, --config FILE    configuration with a \"run\" section (docs/app.md)\n"
            "  -o, --output FILE    JSON lines (default - = stdout; --output none with --udp)\n"
            "  -u, --udp HOST:PORT  also send every line as one UDP datagram (numeric address\n"
            "                       recommended with the static binary; PORT numeric)\n"
            "  -n, --count N        stop after N result sets, 1 .. 10^12 (default: until\n"
            "                       SIGINT/SIGTERM)\n"
            "  -t, --timeout-ms MS  no interrupt within MS: a PL restart if its configuration is\n"
            "                       lost (reprogrammed), else an error (1 .. 86400000, default 2000)\n"
            "      --no-configure   do not program the PL (it is already running)\n"
            "      --record TRACE   record every register access (replay with replay:TRACE)\n"
            "      --allow-devmem   permit the devmem: backend (/dev/mem, bypasses the kernel)\n"
            "      --raw            write the raw amplitudes {\"t\", \"agent\", \"v\": [X1,X2,Y1,Y2]}\n"
            "                       instead of positions (input of solve / calibrate-electrical)\n"
            "      --format F       json (default) or csv: a header line, then one line per\n"
            "                       agent and set (UDP datagrams carry no header)\n"
            "      --mqtt URL       also publish every result set to an MQTT broker (default:\n"
            "                       config output.mqtt): mqtt://[user[:pass]@]host[:port]/ or\n"
            "                       mqtts://...; topics psdrx/ID/positions and psdrx/ID/status\n"
            "                       (docs/site.md); a broker that is down costs dropped sets only\n"
            "      --receiver-id ID topic level ID (default output.receiver_id, else host name)\n"
            "      --mqtt-user U, --mqtt-password-file F (first line), --mqtt-cafile CA (mqtts)\n"
            "  -h, --help           this text\n"
            "exit codes: 0 ok (also when stopped by SIGINT/SIGTERM), 2 usage, 3 config (also:\n"
            "            a tone band in use without its run.tone_coefs words),\n"
            "            4 output, 7 device (open, MAGIC/VERSION, bus error, timeout, no\n"
            "            complete sock: response within 5 s, 1000 interrupts in a row without a\n"
            "            new set, 9 PL restarts in a row without a set between)\n");
}

/* the own options of run */
typedef struct {
    const cli_cmd *cli;
    const char *spec, *udp, *record;
    int raw, csv, configure, allow_devmem, timeout_ms;
    unsigned long long count;
    mqtt_args ma;
} run_opts;

static int run_opt(void *ctx, int o, const char *arg)
{
    run_opts *r = ctx;
    unsigned long long t;
    int rc;
    switch (o) {
    case 'd': r->spec = arg; break;
    case 'u': r->udp = arg; break;
    case 'n': return cli_opt_uint(r->cli, "--count", arg, 1, PSDRX_RUN_MAX_COUNT, &r->count);
    case 't':
        if ((rc = cli_opt_uint(r->cli, "--timeout-ms", arg, 1, PSDRX_RUN_MAX_TIMEOUT_MS, &t)) ==
            CLI_GO_ON)
            r->timeout_ms = (int)t;
        return rc;
    case 'N': r->configure = 0; break;
    case 'R': r->record = arg; break;
    case 'M': r->allow_devmem = 1; break;
    case 'W': r->raw = 1; break;
    case 'Q': r->ma.url = arg; break;
    case 'U': r->ma.user = arg; break;
    case 'P': r->ma.password_file = arg; break;
    case 'A': r->ma.cafile = arg; break;
    case 'I': r->ma.receiver_id = arg; break;
    case 'F':
        if (strcmp(arg, "json") && strcmp(arg, "csv")) {
            fprintf(stderr, "psdrx run: --format must be json or csv, got \"%s\"\n", arg);
            return PSDRX_EXIT_USAGE;
        }
        r->csv = strcmp(arg, "csv") == 0;
        break;
    default: return PSDRX_EXIT_USAGE;
    }
    return CLI_GO_ON;
}

int cmd_run(int argc, char **argv)
{
    static const struct option extra[] = {{"device", required_argument, NULL, 'd'},
                                          {"udp", required_argument, NULL, 'u'},
                                          {"count", required_argument, NULL, 'n'},
                                          {"timeout-ms", required_argument, NULL, 't'},
                                          {"no-configure", no_argument, NULL, 'N'},
                                          {"record", required_argument, NULL, 'R'},
                                          {"allow-devmem", no_argument, NULL, 'M'},
                                          {"raw", no_argument, NULL, 'W'},
                                          {"format", required_argument, NULL, 'F'},
                                          {"mqtt", required_argument, NULL, 'Q'},
                                          {"mqtt-user", required_argument, NULL, 'U'},
                                          {"mqtt-password-file", required_argument, NULL, 'P'},
                                          {"mqtt-cafile", required_argument, NULL, 'A'},
                                          {"receiver-id", required_argument, NULL, 'I'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "run", .usage = run_usage,
                  .common = CLI_CONFIG | CLI_NEED_CONFIG | CLI_OUTPUT,
                  .need = "--device and --config are required"};
    run_opts r = {.cli = &cc, .configure = 1, .timeout_ms = 2000};
    int prc = cli_parse(&cc, argc, argv, extra, "d:u:n:t:", run_opt, &r);
    if (prc != CLI_GO_ON)
        return prc;
    if (!r.spec)
        return cli_usage_error(&cc, cc.need);
    const char *spec = r.spec, *cfg_path = cc.cfg_path, *out_path = cc.out_path, *udp = r.udp,
               *record = r.record;
    const int raw = r.raw, csv = r.csv, timeout_ms = r.timeout_ms, configure = r.configure,
              allow_devmem = r.allow_devmem;
    const unsigned long long count = r.count;
    const mqtt_args ma = r.ma;
    psdrx_config cfg;
    char err[640];
    if (psdrx_config_load(cfg_path, &cfg, err, sizeof err)) {
        fprintf(stderr, "psdrx run: config error: %s\n", err);
        return PSDRX_EXIT_CONFIG;
    }
    if (!cfg.run.present) {
        fprintf(stderr, "psdrx run: config error: %s: missing section \"run\" (agents, "
                        "window; docs/app.md)\n",
                cfg_path);
        return PSDRX_EXIT_CONFIG;
    }
    psdrx_run_stats st;
    emit_ctx ec; /* with its batch buffer (RUN_BATCH_BYTES) */
    memset(&ec, 0, sizeof ec);
    ec.udp = -1;
    ec.raw = raw;
    ec.csv = csv;
    ec.st = &st;
    if (raw && (ma.url || cfg.output.mqtt[0])) {
        fprintf(stderr, "psdrx run: MQTT publishes positions: not with --raw\n");
        return PSDRX_EXIT_USAGE;
    }
    if (strcmp(out_path, "none") != 0) {
        ec.out = cli_open("run", out_path, "w", "output");
        if (!ec.out)
            return PSDRX_EXIT_IO;
    }
    if (udp) {
        ec.udp = open_udp(udp);
        if (ec.udp < 0) {
            cli_close(ec.out);
            return PSDRX_EXIT_USAGE;
        }
    }
    if (csv && ec.out) {
        char hdr[128];
        size_t hn = psdrx_format_csv_header(hdr, sizeof hdr, raw);
        if (fwrite(hdr, 1, hn, ec.out) != hn || fflush(ec.out) != 0) {
            fprintf(stderr, "psdrx run: write error: %s\n", strerror(errno));
            cli_close(ec.out);
            if (ec.udp >= 0)
                close(ec.udp);
            return PSDRX_EXIT_IO;
        }
    }
    /* SIGINT/SIGTERM from here on: every device wait ends with the stop request (no
     * SA_RESTART: a blocked poll returns EINTR and the backend checks g_stop) */
    struct sigaction sa = {.sa_handler = on_signal};
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    psdrx_dev_opts dopts = {.allow_devmem = allow_devmem, .record_path = record,
                            .stop = &g_stop};
    psdrx_dev *d;
    int rc = PSDRX_EXIT_OK;
    int drc = psdrx_dev_open(spec, &dopts, &d, err, sizeof err);
    if (drc) {
        if (drc == PSDRX_DEV_E_INTR || g_stop) {
            fprintf(stderr, "psdrx run: stopped by a signal while opening the device\n");
            goto out;
        }
        fprintf(stderr, "psdrx run: %s\n", err);
        rc = PSDRX_EXIT_DEVICE;
        goto out;
    }
    psdrx_pl_caps caps;
    if ((drc = psdrx_pl_read_caps(d, &caps, err, sizeof err)) != 0 ||
        (configure && (drc = psdrx_pl_configure(d, &cfg, &caps, err, sizeof err)) != 0)) {
        if (drc == PSDRX_DEV_E_INTR || g_stop) {
            fprintf(stderr, "psdrx run: stopped by a signal while configuring the PL\n");
            goto close;
        }
        if (drc == PSDRX_RUN_E_CONFIG) {
            fprintf(stderr, "psdrx run: config error: %s: %s\n", cfg_path, err);
            rc = PSDRX_EXIT_CONFIG;
            goto close;
        }
        fprintf(stderr, "psdrx run: %s\n", err);
        rc = PSDRX_EXIT_DEVICE;
        goto close;
    }
    char overlap[1024];
    if (psdrx_gold_tone_overlap(&cfg.run, &caps, overlap, sizeof overlap))
        fprintf(stderr, "psdrx run: warning: %s: %s\n", cfg_path, overlap);
    if ((rc = open_mqtt(&ma, &cfg, cfg_path, d, &caps, &ec.mqtt)) != 0)
        goto close;
    psdrx_run_opts ro = {.max_snapshots = count, .timeout_ms = timeout_ms,
                         .configure = configure, .stop = &g_stop};
    int lrc = psdrx_run_loop(d, &cfg, &caps, &ro, emit_line, &ec, &st, err, sizeof err);
    flush_batch(&ec); /* what the loop left (a signal or an error inside a set) */
    if (lrc == PSDRX_RUN_E_CONFIG) {
        fprintf(stderr, "psdrx run: config error: %s: %s\n", cfg_path, err);
        rc = PSDRX_EXIT_CONFIG;
    } else if (lrc) {
        fprintf(stderr, "psdrx run: %s\n", err);
        rc = PSDRX_EXIT_DEVICE;
    } else if (ec.err) {
        rc = PSDRX_EXIT_IO;
    }
    fprintf(stderr,
            "psdrx run: %llu result sets, %llu positions, %llu sets lost, %llu interrupts "
            "missed, %llu spurious; %llu no_signal, %llu not_detected, %llu adc_saturated, "
            "%llu PL restarts\n",
            st.snapshots, st.positions, st.lost_sets, st.missed_irqs, st.spurious, st.no_signal,
            st.not_detected, st.saturated, st.restarts);
    if (ec.mqtt) {
        psdrx_mqtt_counters mc;
        psdrx_mqtt_close(ec.mqtt, &mc); /* the last sets and status, then disconnect */
        fprintf(stderr, "psdrx run: MQTT: %llu sets published, %llu dropped, %llu connects, "
                        "%llu disconnects\n", mc.sets_published, mc.sets_dropped, mc.connects,
                mc.disconnects);
    }
close:
    psdrx_dev_close(d);
out:
    if (ec.udp >= 0)
        close(ec.udp);
    if (ec.out && ec.out != stdout)
        fclose(ec.out);
    return rc;
}

/* length of the valid UTF-8 sequence at s (1 .. 4), 0 if invalid */
static size_t utf8_len(const unsigned char *s)
{
    unsigned c = s[0];
    size_t n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (n == 0 || (n == 2 && c < 0xc2) || (n == 4 && c > 0xf4))
        return 0;
    for (size_t i = 1; i < n; i++)
        if ((s[i] >> 6) != 2)
            return 0;
    if (n == 3 && ((c == 0xe0 && s[1] < 0xa0) || (c == 0xed && s[1] >= 0xa0)))
        return 0; /* overlong, surrogate */
    if (n == 4 && ((c == 0xf0 && s[1] < 0x90) || (c == 0xf4 && s[1] >= 0x90)))
        return 0;
    return n;
}

/* s as a JSON string: quotes, backslashes and control characters escaped; a byte that is
 * not part of valid UTF-8 is written as the code point of the same value (\u00XX) */
static void print_json_string(FILE *f, const char *str)
{
    const unsigned char *s = (const unsigned char *)str;
    fputc('"', f);
    while (*s) {
        size_t n = utf8_len(s);
        if (*s == '"' || *s == '\\')
            fprintf(f, "\\%c", *s);
        else if (*s < 0x20 || *s == 0x7f || n == 0)
            fprintf(f, "\\u%04x", *s);
        else {
            fwrite(s, 1, n, f);
            s += n;
            continue;
        }
        s++;
    }
    fputc('"', f);
}

static void probe_usage(FILE *o)
{
    fprintf(o, "usage: psdrx probe --device SPEC [--allow-devmem]\n"
               "\n"
               "Opens the device (checks MAGIC and VERSION) and prints the identification and\n"
               "capability registers as one JSON object.\n"
               "  -d, --device SPEC   uio:NAME | sock:PATH | sock:tcp:ADDR:PORT | replay:TRACE | devmem:ADDR\n"
               "      --allow-devmem  permit devmem:\n"
               "  -h, --help          this text\n"
               "exit codes: 0 ok, 2 usage, 7 device error\n");
}

int cmd_probe(int argc, char **argv)
{
    static const struct option extra[] = {{"device", required_argument, NULL, 'd'},
                                          {"allow-devmem", no_argument, NULL, 'M'},
                                          {NULL, 0, NULL, 0}};
    cli_cmd cc = {.name = "probe", .usage = probe_usage};
    run_opts r = {.cli = &cc};
    int prc = cli_parse(&cc, argc, argv, extra, "d:", run_opt, &r);
    if (prc != CLI_GO_ON)
        return prc;
    if (!r.spec)
        return cli_usage_error(&cc, "--device is required");
    const char *spec = r.spec;
    psdrx_dev_opts dopts = {.allow_devmem = r.allow_devmem};
    psdrx_dev *d;
    char err[640];
    if (psdrx_dev_open(spec, &dopts, &d, err, sizeof err)) {
        fprintf(stderr, "psdrx probe: %s\n", err);
        return PSDRX_EXIT_DEVICE;
    }
    static const struct {
        const char *name;
        uint32_t off;
    } regs[] = {{"magic", PSDRX_MAGIC_OFFSET}, {"version", PSDRX_VERSION_OFFSET},
                {"caps0", PSDRX_CAPS0_OFFSET}, {"caps1", PSDRX_CAPS1_OFFSET},
                {"caps2", PSDRX_CAPS2_OFFSET}, {"caps3", PSDRX_CAPS3_OFFSET},
                {"ctrl", PSDRX_CTRL_OFFSET},
                {"status", PSDRX_STATUS_OFFSET}, {"flags", PSDRX_FLAGS_OFFSET}};
    printf("{\"device\": ");
    print_json_string(stdout, spec);
    printf(", \"backend\": \"%s\"", psdrx_dev_kind(d));
    for (size_t i = 0; i < sizeof regs / sizeof regs[0]; i++) {
        uint32_t v;
        if (psdrx_dev_read32(d, regs[i].off, &v)) {
            printf("}\n");
            fprintf(stderr, "psdrx probe: %s\n", psdrx_dev_error(d));
            psdrx_dev_close(d);
            return PSDRX_EXIT_DEVICE;
        }
        printf(", \"%s\": \"0x%08x\"", regs[i].name, v);
    }
    printf("}\n");
    psdrx_dev_close(d);
    return PSDRX_EXIT_OK;
}
