# The §4 two-queue stick in a power-law wind, with the drop-to-drop scatter of a real pass:
# para-sim montecarlo --config config/montecarlo_stick.yaml --runs 2000 (DESIGN §8). The
# dispersion: block is read by `montecarlo` and `plan --dispersion` only; `jump` skips it and
# the nodes ignore it (rcl parses it; no node declares it), so this is still a params file.
/**:
  ros__parameters:
    model: paper            # the inflation constants: paper (Eq. 5 in S, n fitted on V2 alone) or fill_time (Knacke's n·D0/v_s); physics/profiles.py
    aircraft:
      speed: 100.0          # m/s (paper Table 3)
      altitude: 1000.0      # m above the drop zone (paper Table 3)
      heading: 90.0         # deg true: the track runs east
    stick:
      masses: [90.0, 120.0, 70.0, 145.0, 90.0, 90.0]   # kg (Table 3 values)
      queues: 2
      interval: 0.4         # s (paper §4.2)
      exit_width: 2.5       # m (paper §4.2)
    wind:
      profile: power
      speed: 5.0            # m/s at 10 m
      direction: 250.0      # deg true, FROM
      reference_height: 10.0
      exponent: 0.143       # 1/7, open terrain (REFERENCES.md)
    dispersion:
      # Exit timing scatter of a jumpmaster-paced door: σ 0.05 s per jumper (engineering estimate;
      # the issue's ±0.1 s is two σ).
      exit_time: {dist: normal, sigma: 0.05}
      mass: {dist: normal, sigma: 3.0}            # kg: equipment and weighing scatter (estimate)
      fill_constant: {dist: normal, sigma: 0.3}   # about 4 % of the paper profile's n = 7.1 (opening-to-opening scatter, estimate)
      wind:
        speed: {dist: normal, sigma: 1.0}         # m/s: forecast error (REFERENCES.md: soundings 30 min apart differ by ~4 m/s over 1 km)
        direction: {dist: uniform, half_width: 15.0}   # deg
      turbulence: light                           # Dryden, W20 = 15 kt (MIL-F-8785C)
