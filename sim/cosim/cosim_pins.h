// ADC pin driver of the co-simulation: two dual parallel-CMOS 12-bit ADCs as psdrx_top sees
// them (docs/adc.md). The PL forwards the 10 MHz sample clock to the ADCs (adc_clk0_out,
// adc_clk1_out, generated from the fabric clock by psdrx_adc_clkgen); like the part, the model
// presents the next conversion after each falling edge of that clock, so the capture register
// in psdrx_top samples stable data on the rising edge. A code at either end of the 12-bit
// range drives the channel's out-of-range (OTR) pin, as the AD9238 does.
#pragma once

#include <cstdint>

#include "Vpsdrx_top.h"

struct CosimPins {
    uint64_t next_sample = 0;  // index of the next sample quadruple to present
    bool started = false;      // the record starts once the client enables the ADC capture
    bool adc_clk = false;      // last seen level of the forwarded ADC clock
};

constexpr int kAdcBits = 12;

inline void cosim_pins_init(Vpsdrx_top& top) {
    top.adc_data = 0;
    top.adc_otr = 0;
}

// Called once per fabric cycle, before the rising fabric edge, with the outputs of the last
// evaluation.
inline void cosim_pins_drive(Vpsdrx_top& top, CosimPins& p, const int16_t* samples, uint64_t n_samples) {
    const bool clk_now = top.adc_clk0_out != 0;
    if (p.adc_clk && !clk_now) {
        // Falling ADC clock edge: the ADC presents the next conversion.
        uint64_t word = 0;
        uint32_t otr = 0;
        if (p.started && p.next_sample < n_samples) {
            const int16_t* s = samples + 4 * p.next_sample;
            for (int ch = 0; ch < 4; ++ch) {
                int v = s[ch];
                if (v <= -(1 << (kAdcBits - 1)) || v >= (1 << (kAdcBits - 1)) - 1) otr |= 1u << ch;
                if (v < -(1 << (kAdcBits - 1))) v = -(1 << (kAdcBits - 1));
                if (v > (1 << (kAdcBits - 1)) - 1) v = (1 << (kAdcBits - 1)) - 1;
                word |= uint64_t(uint32_t(v) & ((1u << kAdcBits) - 1)) << (kAdcBits * ch);
            }
            ++p.next_sample;
        }
        top.adc_data = word;
        top.adc_otr = otr;
    }
    p.adc_clk = clk_now;
}
