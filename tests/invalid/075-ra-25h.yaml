version: 1
rate: 1 Hz
observations:
  - name: crab
    mode: track
    target: {ra: "25h00m00s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
    duration: 2 min
