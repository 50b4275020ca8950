/*
 * psdrx MQTT output (libmosquitto, threaded network loop): one message per result set on
 * psdrx/<receiver>/positions, a retained psdrx/<receiver>/status and its last will. Topics,
 * schema and QoS: docs/site.md.
 *
 * Contract: psdrx_mqtt_add() never blocks and never waits for the network: it formats into a
 * buffer allocated at open and hands complete sets to libmosquitto's queue (the library's
 * network thread writes them). A set that cannot be handed over (no connection, or more than
 * PSDRX_MQTT_MAX_QUEUED sets not yet written out) is dropped and counted. The network thread
 * reconnects with exponential back-off (1 .. 30 s) and republishes the retained status on every
 * connect. Built only with libmosquitto (CMake PSDRX_MQTT); psdrx_mqtt_available() says so.
 */
#ifndef PSDRX_MQTT_OUT_H
#define PSDRX_MQTT_OUT_H

#include <stddef.h>
#include <stdint.h>

#include "psdrx/config.h"
#include "psdrx/core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* sets handed to the library and not yet written to the socket, beyond which sets are dropped */
#define PSDRX_MQTT_MAX_QUEUED 2000
#define PSDRX_MQTT_MAX_ID 64

typedef struct psdrx_mqtt psdrx_mqtt;

typedef struct {
    const char *url;          /* mqtt://[user[:password]@]host[:port][/] or mqtts://... (TLS) */
    const char *receiver_id;  /* topic level: [A-Za-z0-9_.-]{1,64} */
    const char *username;     /* overrides the URL's user when non-NULL */
    const char *password;     /* overrides the URL's password when non-NULL */
    const char *cafile;       /* TLS: CA certificate file (mqtts:// only; NULL: the OS store) */
    double amp_sigma[PSDRX_NCH]; /* RMS noise of each raw amplitude, for the covariance (0: none) */
    uint64_t config_digest;   /* FNV-1a 64 of the configuration file (status message) */
    uint32_t pl_magic, pl_version; /* PL identification registers (status message) */
    int keepalive_s;          /* MQTT keep-alive (0: 10 s) */
    double span_s[2];         /* [0] tone, [1] Gold: the time a position averages over, ending
                                 at its t [s] (the tone window, the Gold period), added to each
                                 entry as "span" (0: not added) */
} psdrx_mqtt_opts;

typedef struct {
    unsigned long long sets_published;   /* handed to the library while connected */
    unsigned long long sets_dropped;     /* not connected or queue full */
    unsigned long long msgs_written;     /* messages (sets and status) written out */
    unsigned long long connects;         /* successful CONNACKs */
    unsigned long long disconnects;      /* lost or refused connections */
} psdrx_mqtt_counters;

/* 1 when the build has libmosquitto. */
int psdrx_mqtt_available(void);

/* Parse opts->url, connect asynchronously and start the network thread. A broker that is down
 * is not an error (the thread keeps trying). Returns 0, or -1 with err filled (bad URL, bad id,
 * TLS files unreadable, no libmosquitto). model and run give the covariance's solve chain and
 * which agents make up a tone set and a Gold set. */
int psdrx_mqtt_open(const psdrx_mqtt_opts *opts, const psdrx_model *model,
                    const psdrx_run_config *run, psdrx_mqtt **out, char *err, size_t errlen);

/* One line of a result set: line is the JSON object the line output writes (with or without
 * the trailing newline). Appends the position's covariance (mm^2) when the amplitude noise is
 * known and status is ok or adc_saturated, and the span of the agent's kind (opts.span_s). The set is published when all agents of its kind
 * (tone or Gold, run.agents) are in, or for a line without agent at once; a line of an agent
 * already in the pending set publishes that set first (a line was missing). Never blocks. Returns 0, or -1 when the line does
 * not fit the message buffer (it is dropped and counted). */
int psdrx_mqtt_add(psdrx_mqtt *m, double t, int agent, int has_agent, const char *line,
                   size_t len, const double *raw_v);

/* Republish the retained status with these run counters (call about once a second; cheap). */
void psdrx_mqtt_status(psdrx_mqtt *m, unsigned long long sets_read,
                       unsigned long long positions, unsigned long long lost_sets,
                       unsigned long long restarts);

void psdrx_mqtt_counters_get(const psdrx_mqtt *m, psdrx_mqtt_counters *c);

/* Publish incomplete sets and the retained status "offline" (clean stop), wait up to 1 s for
 * them to be written, disconnect, stop the thread, free; final gets the counters (may be NULL). */
void psdrx_mqtt_close(psdrx_mqtt *m, psdrx_mqtt_counters *final);

/* FNV-1a 64 of a file's bytes (0 when unreadable). */
uint64_t psdrx_fnv1a64_file(const char *path);

#ifdef __cplusplus
}
#endif
#endif
