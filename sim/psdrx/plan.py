"""The product's signal plan: every module of psdrx takes these from here.

FS_HZ             ADC sample rate [samples/s] of the four channels
TONES_HZ          default tone of each PL tone band, in band order [Hz]
NOISE_HZ          default noise-reference band centre [Hz]: 10 kHz from the 60 and 80 kHz
                  tones, as far as the tone bands are from each other
BW_HZ             default -3 dB bandwidth of every band-pass [Hz]
DECIM             decimation of the tone path before its band-passes (FS_HZ / DECIM = 400 kS/s)
CARRIER_HZ        Gold-code carrier (one chip = one carrier period) [Hz]
SAMPLES_PER_CHIP  ADC samples per Gold chip, FS_HZ / CARRIER_HZ
"""

FS_HZ = 10e6
TONES_HZ = (40e3, 50e3, 60e3, 80e3)
NOISE_HZ = 70e3
BW_HZ = 2000.0
DECIM = 25
CARRIER_HZ = 50e3
SAMPLES_PER_CHIP = int(FS_HZ / CARRIER_HZ)
