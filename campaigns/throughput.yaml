# Throughput probe (docs/speed.md): the example campaign's runs with 60 seeds, 240 runs of the
# first 700 s of case 1, so the rate is that of the runs, not of the workers' start (the
# 12-run example spends most of its 4-5 s starting the Dask cluster); 12 seeds per task, so
# each task's fixed cost (code check, seas, row file) is shared. Run it with --no-analysis:
#   scripts/campaign.sh campaigns/throughput.yaml --workers 2 --out DIR --no-analysis
name: throughput
cases:
  - {case: case1, duration_s: 700}
controllers: [rafc, afc]
seeds: 60
seas:
  - {name: paper}
  - {name: rough, hs: 2.5, tp: 8.0, wave_direction_deg: 120, wind_speed: 12.0,
     wind_direction_deg: 100, current_speed: 0.7, current_direction_deg: 200}
uncertainty: [0.0]
faults: [[]]
batch_size: 12                 # runs per task (one run_core batch)
