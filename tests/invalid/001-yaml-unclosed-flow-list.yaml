version: 1
observations: [
