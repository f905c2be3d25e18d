# An on-the-fly map along Dec rows (lines of constant RA), raster pattern (each row scanned
# towards increasing Dec; the fly-back is a transition), the 19-beam pattern at 53.4 deg.
version: 1
config: fast
rate: 10 Hz
observations:
  - name: m33-map-dec
    mode: otf
    target: {ra: "01h33m50.9s", dec: "+30d39m37s"}
    start: 2026-12-13T12:00:00Z
    scan: {direction: dec, speed: 30 arcsec/s, length: 20 arcmin, rows: 3, spacing: 3 arcmin, pattern: raster}
    rotation: 53.4 deg
