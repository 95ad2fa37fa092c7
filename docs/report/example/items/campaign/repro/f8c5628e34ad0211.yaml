plant_node:
  ros__parameters:
    environment.current_direction_deg: 170.0
    environment.current_speed: 0.8
    environment.hs: 1.5
    environment.wave_direction_deg: 150.0
    environment.wind_direction_deg: 140.0
    environment.wind_speed: 8.0
    environment.wp: 0.8975979010256552
