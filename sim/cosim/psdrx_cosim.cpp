// psdrx co-simulation server: the Verilator model of psdrx_top behind the `sock:` protocol.
//
// The PL model runs in lock-step with its client (the psdrx application, host build or the
// ARM build under qemu-arm): simulated time advances while the server performs a bus
// transaction or waits for the interrupt, exactly as the PL would run beside the ARM. ADC
// samples (a raw file of little-endian int16 quadruples [X1, X2, Y1, Y2] at 10 MS/s, written
// by the scenario simulator) are driven onto psdrx_top's ADC pins through the same capture
// logic the board uses. Protocol: docs/cosim_protocol.md (opcodes, statuses and frame layout
// from sw_arm/include/psdrx/sock_proto.h).
//
// The record starts when the client enables the ADC capture (CTRL.ADC_EN); until then the
// ADC outputs zero. With --beats FILE the harness writes every sample beat that entered
// psdrx_core (little-endian uint64 {X1, X2, Y1, Y2} lanes, in order): the bit-exact model
// chain replays exactly these beats.
//
// Fault hook (docs/cosim_protocol.md, "Fault hooks"): --pl-reset-at-sample N resets the whole
// PL (rst high for 16 fabric cycles, as at power-on: every register back to its default,
// SEQ back to 0) when the ADC is about to present sample N of the record, between two bus
// transactions. The record keeps running through the reset (the emitters do not stop). Every
// reset is logged as a JSON line to --events FILE.
//
// The client connects over a UNIX socket (--socket PATH, the host and qemu-arm clients) or over
// TCP (--tcp ADDR:PORT, the client on the emulated Zynq board reaching the host across QEMU's
// network); the byte protocol is the same.
//
// Usage: psdrx_cosim (--socket PATH | --tcp ADDR:PORT) --samples FILE [--beats FILE]
//                    [--events FILE] [--pl-reset-at-sample N[,N...]] [--idle-cycles N] [--quiet]
#include <cerrno>
#include <cinttypes>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <unistd.h>

#include "Vpsdrx_top.h"
#include "Vpsdrx_top___024root.h"
#include "verilated.h"

#include "cosim_pins.h"
#include "psdrx/sock_proto.h"

namespace {


constexpr uint64_t kCyclesPerMs = 100000;  // 100 MHz fabric clock
constexpr uint64_t kBusTimeout = 10000;    // cycles before a bus transaction counts as hung
constexpr uint64_t kEndGrace = 50000;      // cycles the pipelines may drain after the last sample

struct Options {
    std::string socket_path;
    std::string tcp_addr;       // --tcp ADDR:PORT (IPv4 numeric address)
    std::string samples_path;
    std::string beats_path;
    std::string events_path;
    std::vector<uint64_t> reset_at;  // sample indices of scheduled PL resets (ascending)
    uint64_t idle_cycles = 16;  // PS-side gap per transaction (GP0 latency, cycles)
    bool quiet = false;
};

class Sim {
public:
    explicit Sim(const Options& opt) : opt_(opt), ctx_(new VerilatedContext), top_(new Vpsdrx_top(ctx_.get())) {
        map_samples();
        if (!opt_.beats_path.empty()) {
            beats_ = std::fopen(opt_.beats_path.c_str(), "wb");
            if (!beats_) {
                std::fprintf(stderr, "psdrx_cosim: cannot write %s: %s\n", opt_.beats_path.c_str(), std::strerror(errno));
                std::exit(2);
            }
        }
        if (!opt_.events_path.empty()) {
            events_ = std::fopen(opt_.events_path.c_str(), "w");
            if (!events_) {
                std::fprintf(stderr, "psdrx_cosim: cannot write %s: %s\n", opt_.events_path.c_str(), std::strerror(errno));
                std::exit(2);
            }
        }
        cosim_pins_init(*top_);
        top_->rst = 1;
        for (int i = 0; i < 16; ++i) tick();
        top_->rst = 0;
        for (int i = 0; i < 16; ++i) tick();
    }
    ~Sim() {
        top_->final();
        if (beats_) std::fclose(beats_);
        if (events_) std::fclose(events_);
        if (samples_ && samples_ != MAP_FAILED) munmap(const_cast<int16_t*>(samples_), samples_bytes_);
    }

    uint64_t cycle() const { return cycle_; }
    uint64_t irq_count() const { return irq_count_; }
    uint64_t samples_total() const { return n_samples_; }
    uint64_t samples_fed() const { return pins_.next_sample; }
    uint64_t beats() const { return n_beats_; }
    uint64_t resets() const { return next_reset_; }
    bool input_ended() const { return pins_.next_sample >= n_samples_; }

    // One fabric clock cycle; the ADC pins advance with their own clock (cosim_pins.h).
    void tick() {
        top_->clk = 0;
        Vpsdrx_top___024root* r = top_->rootp;
        if (!pins_.started && r->psdrx_top__DOT__adc_en) pins_.started = true;
        cosim_pins_drive(*top_, pins_, samples_, n_samples_);
        top_->eval();
        if (r->psdrx_top__DOT__smp_tvalid && r->psdrx_top__DOT__smp_tready) {
            ++n_beats_;
            if (beats_) {
                const uint64_t w = r->psdrx_top__DOT__smp_tdata;
                uint8_t b[8];
                for (int i = 0; i < 8; ++i) b[i] = uint8_t(w >> (8 * i));
                std::fwrite(b, 1, 8, beats_);
            }
        }
        top_->clk = 1;
        top_->eval();
        const bool irq = top_->irq != 0;
        if (irq && !irq_prev_) ++irq_count_;
        irq_prev_ = irq;
        ++cycle_;
    }

    bool irq() const { return top_->irq != 0; }

    int32_t write32(uint32_t addr, uint32_t data) {
        idle();
        top_->s_axil_awaddr = addr;
        top_->s_axil_awprot = 0;
        top_->s_axil_awvalid = 1;
        top_->s_axil_wdata = data;
        top_->s_axil_wstrb = 0xF;
        top_->s_axil_wvalid = 1;
        top_->s_axil_bready = 1;
        bool aw = false, w = false;
        uint64_t start = cycle_;
        while (!(aw && w)) {
            top_->clk = 0;
            top_->eval();
            const bool aw_hs = top_->s_axil_awvalid && top_->s_axil_awready;
            const bool w_hs = top_->s_axil_wvalid && top_->s_axil_wready;
            tick();
            if (aw_hs) { aw = true; top_->s_axil_awvalid = 0; }
            if (w_hs) { w = true; top_->s_axil_wvalid = 0; }
            if (cycle_ - start > kBusTimeout) return hung("write", addr);
        }
        return response([this] { return top_->s_axil_bvalid != 0; },
                        [this] { return uint32_t(top_->s_axil_bresp); }, top_->s_axil_bready, start,
                        "write response", addr);
    }

    int32_t read32(uint32_t addr, uint32_t* data) {
        idle();
        top_->s_axil_araddr = addr;
        top_->s_axil_arprot = 0;
        top_->s_axil_arvalid = 1;
        top_->s_axil_rready = 1;
        uint64_t start = cycle_;
        for (;;) {
            top_->clk = 0;
            top_->eval();
            const bool ar_hs = top_->s_axil_arvalid && top_->s_axil_arready;
            tick();
            if (ar_hs) { top_->s_axil_arvalid = 0; break; }
            if (cycle_ - start > kBusTimeout) return hung("read", addr);
        }
        return response([this] { return top_->s_axil_rvalid != 0; },
                        [this, data] {
                            const uint32_t resp = top_->s_axil_rresp;
                            *data = resp == 0 ? uint32_t(top_->s_axil_rdata) : 0u;
                            return resp;
                        },
                        top_->s_axil_rready, start, "read data", addr);
    }

    // Run until the level interrupt is asserted, the simulated timeout passes, or the sample
    // record ends (then PSDRX_SOCK_ST_END: no further results can come).
    int32_t wait_irq(uint32_t timeout_ms) {
        const uint64_t limit = cycle_ + uint64_t(timeout_ms) * kCyclesPerMs;
        uint64_t end_at = 0;
        while (!irq()) {
            // After the last sample, allow the pipelines to drain (results of the last window or
            // code period) before reporting the end of the record.
            if (input_ended()) {
                if (!end_at) end_at = cycle_ + kEndGrace;
                if (cycle_ >= end_at) return PSDRX_SOCK_ST_END;
            }
            if (cycle_ >= limit) return PSDRX_SOCK_ST_TIMEOUT;
            maybe_reset();
            // Run in bursts: the interrupt is checked every cycle inside tick().
            for (int i = 0; i < 64 && !irq_prev_; ++i) tick();
        }
        return PSDRX_SOCK_ST_OK;
    }

private:
    // The response channel of a transaction started at cycle start: a tick per cycle until
    // valid(); take() reads the response (BRESP / RRESP, and the data) before the handshake's
    // tick, then ready drops. OK or SLVERR; hung() after kBusTimeout cycles.
    template <class Valid, class Take, class Ready>
    int32_t response(Valid valid, Take take, Ready& ready, uint64_t start, const char* what, uint32_t addr) {
        for (;;) {
            top_->clk = 0;
            top_->eval();
            if (valid()) {
                const uint32_t resp = take();
                tick();
                ready = 0;
                return resp == 0 ? PSDRX_SOCK_ST_OK : PSDRX_SOCK_ST_SLVERR;
            }
            tick();
            if (cycle_ - start > kBusTimeout) return hung(what, addr);
        }
    }

    void idle() {
        for (uint64_t i = 0; i < opt_.idle_cycles; ++i) tick();
        maybe_reset();
    }
    // A scheduled PL reset whose sample has come: applied only between bus transactions (a
    // PS-driven reset waits for the GP port to be idle), 16 cycles as at power-on.
    void maybe_reset() {
        if (next_reset_ >= opt_.reset_at.size() || pins_.next_sample < opt_.reset_at[next_reset_]) return;
        ++next_reset_;
        if (!opt_.quiet)
            std::fprintf(stderr, "psdrx_cosim: PL reset at cycle %" PRIu64 ", sample %" PRIu64 ", beat %" PRIu64 "\n",
                         cycle_, pins_.next_sample, n_beats_);
        if (events_) {
            std::fprintf(events_, "{\"event\": \"pl_reset\", \"cycle\": %" PRIu64 ", \"sample\": %" PRIu64
                         ", \"beat\": %" PRIu64 "}\n", cycle_, pins_.next_sample, n_beats_);
            std::fflush(events_);
        }
        top_->rst = 1;
        for (int i = 0; i < 16; ++i) tick();
        top_->rst = 0;
        for (int i = 0; i < 16; ++i) tick();
    }
    int32_t hung(const char* what, uint32_t addr) {
        std::fprintf(stderr, "psdrx_cosim: AXI4-Lite %s at 0x%04x did not complete in %" PRIu64 " cycles\n",
                     what, addr, kBusTimeout);
        top_->s_axil_awvalid = 0;
        top_->s_axil_wvalid = 0;
        top_->s_axil_arvalid = 0;
        return PSDRX_SOCK_ST_SLVERR;
    }
    void map_samples() {
        int fd = ::open(opt_.samples_path.c_str(), O_RDONLY);
        if (fd < 0) {
            std::fprintf(stderr, "psdrx_cosim: cannot open samples %s: %s\n", opt_.samples_path.c_str(), std::strerror(errno));
            std::exit(2);
        }
        struct stat st {};
        if (fstat(fd, &st) != 0 || st.st_size <= 0 || st.st_size % 8 != 0) {
            std::fprintf(stderr, "psdrx_cosim: %s: expected a non-empty file of int16 quadruples (size %% 8 == 0)\n",
                         opt_.samples_path.c_str());
            std::exit(2);
        }
        samples_bytes_ = size_t(st.st_size);
        void* p = mmap(nullptr, samples_bytes_, PROT_READ, MAP_PRIVATE, fd, 0);
        ::close(fd);
        if (p == MAP_FAILED) {
            std::fprintf(stderr, "psdrx_cosim: mmap %s: %s\n", opt_.samples_path.c_str(), std::strerror(errno));
            std::exit(2);
        }
        samples_ = static_cast<const int16_t*>(p);
        n_samples_ = samples_bytes_ / 8;
    }

    Options opt_;
    std::unique_ptr<VerilatedContext> ctx_;
    std::unique_ptr<Vpsdrx_top> top_;
    const int16_t* samples_ = nullptr;
    size_t samples_bytes_ = 0;
    uint64_t n_samples_ = 0;
    CosimPins pins_;
    std::FILE* beats_ = nullptr;
    std::FILE* events_ = nullptr;
    size_t next_reset_ = 0;
    uint64_t n_beats_ = 0;
    uint64_t cycle_ = 0;
    uint64_t irq_count_ = 0;
    bool irq_prev_ = false;
};

// all `len` bytes through read(2) or write(2), resumed after EINTR and short transfers;
// false on an error or an end of file
template <typename Byte, typename Io>
bool transfer_full(int fd, Byte* p, size_t len, Io io) {
    while (len) {
        ssize_t r = io(fd, p, len);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) return false;
        p += r;
        len -= size_t(r);
    }
    return true;
}

bool read_full(int fd, void* buf, size_t len) {
    return transfer_full(fd, static_cast<uint8_t*>(buf), len, ::read);
}

bool write_full(int fd, const void* buf, size_t len) {
    return transfer_full(fd, static_cast<const uint8_t*>(buf), len, ::write);
}

void usage(FILE* f) {
    std::fprintf(f,
                 "usage: psdrx_cosim (--socket PATH | --tcp ADDR:PORT) --samples FILE [--beats FILE]\n"
                 "                   [--events FILE] [--pl-reset-at-sample N[,N...]] [--idle-cycles N] [--quiet]\n"
                 "  Serves the Verilator model of psdrx_top on the UNIX socket PATH or on TCP ADDR:PORT\n"
                 "  (an IPv4 address; sock: protocol, docs/cosim_protocol.md), fed with the int16\n"
                 "  [X1,X2,Y1,Y2] samples of FILE at 10 MS/s.\n"
                 "  --beats FILE     write every sample beat that entered psdrx_core (uint64 LE)\n"
                 "  --events FILE    write the fault events (PL resets) as JSON lines\n"
                 "  --pl-reset-at-sample N[,N...]  reset the whole PL when the ADC reaches sample N\n"
                 "                   (fault hook: every register back to its default, SEQ to 0)\n"
                 "  --idle-cycles N  fabric cycles before each bus transaction (PS-side latency, default 16)\n"
                 "  --quiet          no statistics on exit\n"
                 "Exit status: 0 after the client disconnected, 2 on bad arguments or files.\n");
}

}  // namespace

int main(int argc, char** argv) {
    Options opt;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&](const char* name) -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "psdrx_cosim: %s needs a value\n", name);
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--socket") opt.socket_path = next("--socket");
        else if (a == "--tcp") opt.tcp_addr = next("--tcp");
        else if (a == "--samples") opt.samples_path = next("--samples");
        else if (a == "--beats") opt.beats_path = next("--beats");
        else if (a == "--events") opt.events_path = next("--events");
        else if (a == "--pl-reset-at-sample") {
            std::string v = next("--pl-reset-at-sample");
            size_t pos = 0;
            while (pos <= v.size()) {
                size_t comma = v.find(',', pos);
                std::string item = v.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
                char* end = nullptr;
                unsigned long long n = std::strtoull(item.c_str(), &end, 10);
                if (item.empty() || *end || (!opt.reset_at.empty() && n <= opt.reset_at.back())) {
                    std::fprintf(stderr, "psdrx_cosim: --pl-reset-at-sample needs ascending sample indices, got '%s'\n", v.c_str());
                    return 2;
                }
                opt.reset_at.push_back(n);
                if (comma == std::string::npos) break;
                pos = comma + 1;
            }
        }
        else if (a == "--idle-cycles") opt.idle_cycles = std::strtoull(next("--idle-cycles").c_str(), nullptr, 10);
        else if (a == "--quiet") opt.quiet = true;
        else if (a == "-h" || a == "--help") { usage(stdout); return 0; }
        else {
            std::fprintf(stderr, "psdrx_cosim: unknown argument '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        }
    }
    if (opt.socket_path.empty() == opt.tcp_addr.empty() || opt.samples_path.empty()) {
        usage(stderr);
        return 2;
    }
    std::signal(SIGPIPE, SIG_IGN);

    Sim sim(opt);

    int srv = -1;
    std::string where;
    if (!opt.socket_path.empty()) {
        srv = ::socket(AF_UNIX, SOCK_STREAM, 0);
        sockaddr_un sa {};
        sa.sun_family = AF_UNIX;
        if (opt.socket_path.size() >= sizeof sa.sun_path) {
            std::fprintf(stderr, "psdrx_cosim: socket path too long\n");
            return 2;
        }
        std::strcpy(sa.sun_path, opt.socket_path.c_str());
        ::unlink(opt.socket_path.c_str());
        where = opt.socket_path;
        if (srv < 0 || ::bind(srv, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0 || ::listen(srv, 1) != 0) {
            std::fprintf(stderr, "psdrx_cosim: cannot listen on %s: %s\n", where.c_str(), std::strerror(errno));
            return 2;
        }
    } else {
        const size_t colon = opt.tcp_addr.rfind(':');
        sockaddr_in sa {};
        sa.sin_family = AF_INET;
        char* end = nullptr;
        const unsigned long port = colon == std::string::npos ? 0 : std::strtoul(opt.tcp_addr.c_str() + colon + 1, &end, 10);
        if (colon == std::string::npos || !end || *end || port == 0 || port > 65535 ||
            ::inet_pton(AF_INET, opt.tcp_addr.substr(0, colon).c_str(), &sa.sin_addr) != 1) {
            std::fprintf(stderr, "psdrx_cosim: --tcp needs ADDR:PORT with a numeric IPv4 address and a port 1..65535, got '%s'\n",
                         opt.tcp_addr.c_str());
            return 2;
        }
        sa.sin_port = htons(uint16_t(port));
        where = "tcp " + opt.tcp_addr;
        srv = ::socket(AF_INET, SOCK_STREAM, 0);
        const int one = 1;
        if (srv >= 0) ::setsockopt(srv, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        if (srv < 0 || ::bind(srv, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0 || ::listen(srv, 1) != 0) {
            std::fprintf(stderr, "psdrx_cosim: cannot listen on %s: %s\n", where.c_str(), std::strerror(errno));
            return 2;
        }
    }
    if (!opt.quiet) std::fprintf(stderr, "psdrx_cosim: %" PRIu64 " samples, listening on %s\n", sim.samples_total(), where.c_str());

    int cli = ::accept(srv, nullptr, nullptr);
    if (cli < 0) {
        std::fprintf(stderr, "psdrx_cosim: accept: %s\n", std::strerror(errno));
        return 2;
    }
    if (!opt.tcp_addr.empty()) {
        // one small request/response at a time: no Nagle delay on the responses
        const int one = 1;
        ::setsockopt(cli, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    uint64_t n_req = 0;
    uint8_t req[PSDRX_SOCK_REQ_BYTES];
    while (read_full(cli, req, sizeof req)) {
        const uint32_t op = psdrx_sock_get32(req + PSDRX_SOCK_REQ_OP);
        const uint32_t addr = psdrx_sock_get32(req + PSDRX_SOCK_REQ_ADDR);
        const uint32_t data = psdrx_sock_get32(req + PSDRX_SOCK_REQ_DATA);
        int32_t st = PSDRX_SOCK_ST_OK;
        uint32_t out = 0;
        switch (op) {
        case PSDRX_SOCK_OP_HELLO: out = PSDRX_SOCK_PROTO_VERSION; break;
        case PSDRX_SOCK_OP_READ32:
            st = (addr & 3u) ? int32_t(PSDRX_SOCK_ST_BAD_REQUEST) : sim.read32(addr, &out);
            break;
        case PSDRX_SOCK_OP_WRITE32:
            st = (addr & 3u) ? int32_t(PSDRX_SOCK_ST_BAD_REQUEST) : sim.write32(addr, data);
            break;
        case PSDRX_SOCK_OP_WAIT_IRQ:
            st = sim.wait_irq(data);
            out = uint32_t(sim.irq_count());
            break;
        default: st = PSDRX_SOCK_ST_BAD_REQUEST; break;
        }
        uint8_t resp[PSDRX_SOCK_RESP_BYTES];
        psdrx_sock_pack_resp(resp, st, out);
        if (!write_full(cli, resp, sizeof resp)) break;
        ++n_req;
    }
    ::close(cli);
    ::close(srv);
    if (!opt.socket_path.empty()) ::unlink(opt.socket_path.c_str());
    if (!opt.quiet)
        std::fprintf(stderr, "psdrx_cosim: %" PRIu64 " requests, %" PRIu64 " cycles (%.3f ms PL time), %" PRIu64
                     " of %" PRIu64 " samples fed, %" PRIu64 " beats, %" PRIu64 " interrupts, %" PRIu64 " PL resets\n",
                     n_req, sim.cycle(), double(sim.cycle()) / kCyclesPerMs, sim.samples_fed(), sim.samples_total(),
                     sim.beats(), sim.irq_count(), uint64_t(sim.resets()));
    return 0;
}
