# Paper §3.1: the single parachute system of the parametric studies (Table 2 base case).
# One parameter set for every case. The inflation constants the paper does not give come from
# the model profile (`model`, physics/profiles.py: every value with its source); the paper
# profile's one fitted constant, n, is fitted on the Table 1 C-9 case (V2) alone.
/**:
  ros__parameters:
    model: paper            # the inflation constants: paper (Eq. 5 in S, n fitted on V2 alone) or fill_time (Knacke's n·D0/v_s); physics/profiles.py
    aircraft:
      speed: 100.0          # m/s, deplaning velocity (paper Table 2)
      altitude: 1000.0      # m above the drop zone (paper Table 2)
    drop_zone:
      elevation: 0.0        # m above MSL
    stick:
      masses: [95.0]        # kg, airborne mass (paper Table 2)
      queues: 1
      interval: 0.4         # s (unused with one system)
      exit_width: 2.5       # m (paper §4.2)
      exit_times: []
    parachute:
      nominal_diameter: 11.7   # m, D0 (paper §3.1)
      drag_area: 90.0          # m², (CA)0 of the main canopy (paper §3.1; the text swaps it with the pilot's)
      system_length: 8.0       # m, L0: "each line is 8.0 m long" (paper §3.1; Eq. 6 uses it as L0)
      canopy_length: 5.85      # m, stretched flat circular canopy = D0/2: the bag pays out 13.85 m in all (S1: stretch at 0.3 s)
      pilot_drag_area: 0.95    # m², (CA)ys (paper §3.1, typo fixed)
      canopy_mass: 5.7         # kg, m_s: estimate, 37 g/m² (1.1 oz/yd²) canopy nylon over pi·D0²/4 = 107.5 m² (4.0 kg) + 30 lines × 8 m × 7 g/m (1.7 kg)
      pilot_mass: 1.0          # kg, pilot chute + deployment bag: estimate (no source found)
      deployment_force: 50.0   # N, F_LD bag-strip force of Eq. 2: estimate (the paper gives none; < 1 % of F_L)
    jumper:
      drag_area: 0.5        # m², (CA)w: derived from the ≈ 54 m/s belly-to-earth terminal speed of an 80 kg skydiver (0.44 m²) plus equipment
    physics:
      dt: 0.001             # s, RK4 step while deploying (10 × while inflating and settling)
      dt_descent: 0.5       # s, RK4 step in steady descent (the kernel shortens it where a jumper relaxes faster)
      start_phase: deploying
    publish_rate_hz: 50.0
    real_time_factor: 1.0
