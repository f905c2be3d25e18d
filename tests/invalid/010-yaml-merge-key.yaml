version: 1
base: &base {mode: track, duration: 2 min}
observations:
  - <<: *base
    name: crab
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
