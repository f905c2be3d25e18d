# A MultiBeamOTF map of the Crab region: four RA rows (along lines of constant Dec) at FAST's
# usual 15 arcsec/s with the 21.66 arcmin spacing of the 19-beam receiver, zigzag, the beam
# pattern held at position angle 23.4 deg. Transitions between rows are planned as short as the
# limits allow.
version: 1
config: fast
rate: 10 Hz
observations:
  - name: crab-map-ra
    mode: MultiBeamOTF
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T16:00:00Z
    scan: {direction: ra, speed: 15 arcsec/s, length: 30 arcmin, rows: 4, spacing: 21.66 arcmin, pattern: zigzag}
    rotation: 23.4 deg
