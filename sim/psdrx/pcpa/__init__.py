"""PCPA front end: planar circular photodiode array (seed 000, Zachar, Vakulya, Simon 2020).

Modules
    array       array geometry and per-channel angular sensitivity (SFH 205 F-like)
    scene       beacons, reflecting surfaces, sensor pose (heading, tilt) -> amplitudes;
                multiplexed ADC samples and tone amplitude extraction
    estimators  bearing estimators: least squares with a calibration matrix (section 2.3),
                frequency domain (section 2.4, eq 19-21); calibration builder
    locate      position and heading from bearings (ADoA), exhaustive RANSAC
    bench       `make bench-pcpa`

Conventions (docs/pcpa.md): angles in degrees at the API, radians inside; channel n faces the
sensor-frame azimuth n * 360 / N (counter-clockwise from the sensor x axis); a bearing is the
sensor-frame azimuth of a beacon; world bearing = heading + bearing.
"""
