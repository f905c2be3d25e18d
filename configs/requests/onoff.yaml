# On/off calibration of 3C 147: on, off, on, off tracks of one minute each, the off position
# 30 arcmin east on the sky; the changes between them use the source-switch limits.
version: 1
config: fast
rate: 10 Hz
observations:
  - name: 3c147-onoff
    mode: OnOff
    target: {ra: "05h42m36.1s", dec: "+49d51m07s"}
    off: {ra_offset: 30 arcmin, dec_offset: 0 arcmin}
    start: 2026-12-13T15:00:00Z
    on_time: 60 s
    off_time: 60 s
    cycles: 2
