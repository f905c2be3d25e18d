version: 1
rate: 1 Hz
observations:
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: +91:00:00}
    start: 2026-12-13T16:00:00Z
    duration: 2 min
