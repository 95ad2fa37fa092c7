plant_node:
  ros__parameters:
    environment.current_direction_deg: 200.0
    environment.current_speed: 0.7
    environment.hs: 2.5
    environment.wave_direction_deg: 120.0
    environment.wind_direction_deg: 100.0
    environment.wind_speed: 12.0
    environment.wp: 0.7853981633974483
