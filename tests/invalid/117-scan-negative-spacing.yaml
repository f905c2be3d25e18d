version: 1
rate: 1 Hz
observations:
  - name: m31
    mode: otf
    target: {ra: "00h42m44.3s", dec: "+41d16m09s"}
    start: 2026-12-13T12:00:00Z
    scan: {direction: ra, speed: 15 arcsec/s, length: 20 arcmin, rows: 5, spacing: -3 arcmin}
