version: 1
rate: 1 Hz
observations:
  crab: {mode: track}
