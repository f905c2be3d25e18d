version: 1
rate: 1 Hz
observations:
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
    duration: 2 min
  - name: b0329
    mode: track
    target: {ra: "03h32m59.37s", dec: "+54d34m43.6s"}
    start: 2026-12-13T16:01:00Z
    duration: 2 min
