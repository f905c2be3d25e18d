version: 1
rate: 1 Hz
