# The Northern Clipper offshore supply vessel: the DPS suite's default vessel, in one file.
#
# model, tau_max and dimensions: the paper's plant (spec section 2; SI units, not kN), the
# one hull every node and study of the suite uses by default (dps_common.vessel).
# thruster_layout: the thrusters the allocation and the thruster plant use (case 3, Level 3,
# --thrusters); a layout file of its own (plant_node / thrust_allocator parameter
# thrusters_file) replaces it. Keys per thruster: dps_common/thrusters.py ThrusterConfig.
#
# The thruster layout and its data, and how they sit on this hull:
# Layout and data: Fossen, Sagatun & Sorensen (1996), "Identification of dynamically
# positioned ships", Control Engineering Practice 4(3):369-376, as Fossen's simulators use it:
#  - PythonVehicleSimulator src/python_vehicle_simulator/vehicles/supply.py
#    (github.com/cybergalactic/PythonVehicleSimulator, commit 7a138c62e1f5): two bow and two
#    stern tunnel thrusters and two main propellers, K = diag(3.2, 3.2, 3.2, 3.2, 31.2, 31.2)
#    N/rpm^2, n_max = (250, 250, 250, 250, 160, 160) rpm ("tunnel thruster: 3.2 * 250^2 =
#    200 kN", "main propeller: 31.2 * 160^2 = 799 kN"), T_n = 1 s, configuration matrix
#    rows X, Y, N: [0 0 0 0 1 1; 1 1 1 1 0 0; 30 22 -22 -30 -8 8];
#  - MSS VESSELS/SIMsupply.m (github.com/cybergalactic/MSS, commit 4c68116a78c4): the same
#    K, n_max and T_n, thrConfig({'T','T','T','T','M','M'}, [30, 22, -22, -30, -L/2, -L/2],
#    [0, 0, 0, 0, 8, -8]) with L = 76.2 m.
# Positions are as published (not scaled): that model is 76.2 m long, the paper's plant
# (spec section 2) 82 m; the published lever arms lie inside the 82 m hull and no source
# gives other ones. Our plant's origin is the point its M and D refer to (midships).
# The x of the main propellers (-L/2 = -38.1 m) does not enter their force (along x).
#
name: Northern Clipper
model:
  # rigid-body plus added mass: kg, kg, kg*m^2
  M: [[5.3122e+6, 0.0, 0.0], [0.0, 8.2831e+6, 0.0], [0.0, 0.0, 3.7454e+9]]
  # linear damping: N*s/m, N*s/m, N*m*s/rad
  D: [[5.0242e+4, 0.0, 0.0], [0.0, 2.7229e+5, -4.3933e+6], [0.0, -4.3933e+6, 4.1894e+8]]
# thrust limits per DOF |tau_i| <= tau_max_i (eq. 4): N, N, N*m
tau_max: [2.268e+6, 2.272e+6, 3.674e+6]
dimensions: {length_m: 82.0, beam_m: 18.0, draught_m: 4.6, mass_kg: 4.5915e+6}
thruster_layout:
  name: Northern Clipper (Fossen, Sagatun and Sorensen 1996 layout)
  thrusters:
    - {name: bow tunnel 1, type: tunnel, x: 30.0, y: 0.0, K: 3.2, n_max: 250.0, T_n: 1.0}
    - {name: bow tunnel 2, type: tunnel, x: 22.0, y: 0.0, K: 3.2, n_max: 250.0, T_n: 1.0}
    - {name: stern tunnel 1, type: tunnel, x: -22.0, y: 0.0, K: 3.2, n_max: 250.0, T_n: 1.0}
    - {name: stern tunnel 2, type: tunnel, x: -30.0, y: 0.0, K: 3.2, n_max: 250.0, T_n: 1.0}
    - {name: starboard main, type: main, x: -38.1, y: 8.0, K: 31.2, n_max: 160.0, T_n: 1.0}
    - {name: port main, type: main, x: -38.1, y: -8.0, K: 31.2, n_max: 160.0, T_n: 1.0}
