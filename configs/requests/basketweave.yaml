# Basketweave: an RA map and then a Dec map of the same field (three rows each), with a
# galactic target (the Crab nebula at l = 184.5575 deg, b = -5.7843 deg).
version: 1
config: fast
rate: 10 Hz
observations:
  - name: crab-weave
    mode: BasketWeaving
    target: {l: 184.5575 deg, b: -5.7843 deg}
    start: 2026-12-13T17:00:00Z
    scan: {speed: 30 arcsec/s, length: 15 arcmin, rows: 3, spacing: 5 arcmin, pattern: zigzag}
