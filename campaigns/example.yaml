# Example campaign (scripts/campaign.sh campaigns/example.yaml): RAFC and AFC on the same
# seas, two sea states, three seeds: 12 runs of the first 700 s of case 1 (the first
# waypoint step, 300-600 s, is scored). Kept small for a shared 2-core machine; add
# controllers, seeds, seas (lists expand) and uncertainties (e.g. [0.0, 0.2]) to grow it.
# The file format is in the docstring of ros2_ws/src/dps_studies/dps_studies/campaign.py.
name: example
cases:
  - {case: case1, duration_s: 700}
controllers: [rafc, afc]
seeds: 3
seas:
  - {name: paper}            # the case's own seas (Hs 0.8 m, wind 2 m/s, current 2 m/s)
  - {name: rough, hs: 2.5, tp: 8.0, wave_direction_deg: 120, wind_speed: 12.0,
     wind_direction_deg: 100, current_speed: 0.7, current_direction_deg: 200}
uncertainty: [0.0]                     # model uncertainty u (drawn per seed)
faults: [[]]                           # intact only: generalized actuation has no thrusters
batch_size: 3
