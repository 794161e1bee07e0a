threshold: 0.7        # eta_e above this (Table 7 sweeps 0.5 / 0.7 / 0.8)
min_elements: 20      # the paper's eta
max_episodes: 40      # qualifying A2C episodes used (the best ones)
max_neighbours: 8
second_ring_draws: 2
deduplicate: true
fan_radius: 3.0
seed: 0
