# A drift scan: the feed holds still where B0329+54 will be half-way through, so the source
# crosses the beam centre at mid-drift; then a drift at a fixed pointing (az, za).
version: 1
config: fast
rate: 10 Hz
observations:
  - name: b0329-drift
    mode: DriftWithAngle
    target: {ra: "03h32m59.37s", dec: "+54d34m43.6s"}
    start: 2026-12-13T13:00:00Z
    duration: 4 min
    rotation: 23.4 deg
  - name: zenith-drift
    mode: drift
    position: {az: 0 deg, za: 0 deg}
    start: 2026-12-13T13:15:00Z
    duration: 4 min
