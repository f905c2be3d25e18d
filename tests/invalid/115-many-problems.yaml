version: 1
rate: 3 Hz
observations:
  - name: a/b
    mode: track
    target: {ra: "05h34m31.94s", dec: 95 deg}
    start: 2026-02-30T16:00:00Z
    duration: 20
    rotaton: 0 deg
