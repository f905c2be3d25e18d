# The next night, chained from the end state of night-2026-12-13.mcap (plan that first, into
# this directory), so that a cron job can plan night after night.
version: 1
config: fast
rate: 10 Hz
atmosphere: {pressure: 887 hPa, temperature: 8 degC, humidity: 0.8}
start_from: {plan: night-2026-12-13.mcap}
observations:
  - name: m33
    mode: track
    target: {ra: "01h33m50.9s", dec: "+30d39m37s"}
    start: 2026-12-14T11:00:00Z
    duration: 10 min
  - name: crab
    mode: track
    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}
    start: 2026-12-14T15:00:00Z
    duration: 10 min
  - name: b0950-08
    mode: track
    target: {ra: "09h53m09.3s", dec: "+07d55m36s"}
    start: 2026-12-14T19:30:00Z
    duration: 10 min
  - name: park
    mode: park
