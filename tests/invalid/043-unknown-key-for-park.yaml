version: 1
rate: 1 Hz
observations:
  - {name: stow, mode: park, duration: 2 min}
