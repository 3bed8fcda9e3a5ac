detection:
  noise_sigma_px: 2
tracking_2d:
  motion:
    measurement_std_px: 2
