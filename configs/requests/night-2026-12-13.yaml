# A night of seven tracks across the sky (north to south), starting from the park position and
# ending with the feed parked. Chain the next night from its end state with
# night-2026-12-14.yaml: plan this one first, into night-2026-12-13.mcap beside it:
#   fastplan plan night-2026-12-13.yaml -o night-2026-12-13.mcap
version: 1
config: fast
rate: 10 Hz
atmosphere: {pressure: 887 hPa, temperature: 8 degC, humidity: 0.8}
start_from: park
observations:
  - name: cas-a
    mode: track
    target: {ra: "23h23m24s", dec: "+58d48m54s"}
    start: 2026-12-13T10:30:00Z
    duration: 10 min
  - name: m31
    mode: track
    target: {ra: "00h42m44.3s", dec: "+41d16m09s"}
    start: 2026-12-13T11:00:00Z
    duration: 10 min
  - name: 3c48
    mode: track
    target: {ra: "01h37m41.3s", dec: "+33d09m35s"}
    start: 2026-12-13T11:30:00Z
    duration: 10 min
  - name: b0329-54
    mode: track
    target: {ra: "03h32m59.37s", dec: "+54d34m43.6s"}
    start: 2026-12-13T12:45:00Z
    duration: 10 min
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-13T14:30:00Z
    duration: 10 min
  - name: 3c147
    mode: track
    target: {ra: "05h42m36.1s", dec: "+49d51m07s"}
    start: 2026-12-13T15:00:00Z
    duration: 10 min
  - name: orion
    mode: track
    target: {ra: "05h35m17.3s", dec: "-05d23m28s"}
    start: 2026-12-13T16:00:00Z
    duration: 10 min
  - name: park
    mode: park
