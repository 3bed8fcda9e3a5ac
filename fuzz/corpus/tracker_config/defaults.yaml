# ocelli tracker settings (docs/tracker-config.md). Units are in the key names;
# a key left out keeps its built-in value.
# threads running the camera stages of one frame set (1: in-line) [>= 1]
camera_threads: 1

# Sphere detection in each camera's images (detect/).
detection:
  # the sphere detector (fast | hough)
  detector: fast
  # radius of the spheres for the perspective correction of their centres (0: none); simulated scenes use the scenario's [>= 0]
  sphere_radius_mm: 10
  # standard deviation of a detected centre per coordinate: the triangulation covariance (and so the 3-D filter's measurement noise), the reprojection limit and the rays' agreement scale with it (used by the main); with estimate_noise, the least noise assumed [> 0]
  noise_sigma_px: 0.3
  # estimate the detection noise online from the reprojection residuals and use it where it exceeds noise_sigma_px (far cameras, blurred or tiny blobs)
  estimate_noise: true
  # the online estimate forgets with a horizon of this many points [>= 1]
  noise_window_points: 500
  # smallest imaged sphere radius accepted [>= 1]
  min_radius_px: 1
  # largest imaged sphere radius accepted [> 0]
  max_radius_px: 40
  # a blob whose centre window (radius + blob.window_margin_px) reaches another blob is kept out of 3-D (its centre is biased by the other's light)
  drop_crowded: true

  # The fast detector: threshold, components, sub-pixel centre.
  blob:
    # auto: background + max(auto_k_sigma * noise, min_contrast) over the frame; adaptive: the same per tile; fixed: fixed_threshold_grey (auto | adaptive | fixed)
    threshold_mode: auto
    # fixed mode: pixels brighter than this grey level [0 to 254]
    fixed_threshold_grey: 60
    # auto/adaptive: the threshold in image noise standard deviations above the background [> 0]
    auto_k_sigma: 8
    # auto/adaptive: the threshold is at least this far above the background [> 0 to 254]
    min_contrast_grey: 20
    # auto/adaptive: background and noise from every n-th pixel of every n-th row [>= 1]
    sample_step_px: 8
    # adaptive: tile side, a multiple of 32 [>= 32]
    adaptive_tile_px: 64
    # coarse scan reads every n-th row whole (0: from min_radius_px; 1: every row) [>= 0]
    scan_row_step_rows: 0
    # minor/major axis ratio of one sphere's blob [> 0 to 1]
    min_roundness: 0.75
    # a less round blob with at least this many discs of its minor radius is flagged merged (touching spheres) [>= 1]
    merged_min_area_factor: 1.5
    # report blobs cut by the image border (flagged) instead of dropping them
    report_clipped: true
    # report merged blobs (flagged) instead of dropping them
    report_merged: true
    # sub-pixel centre: weighted centroid, an ellipse fitted to edge points, or chosen per blob (auto) (auto (per blob: centroid for even discs, ellipse for lit balls) | centroid | ellipse)
    center_method: auto
    # auto: a blob whose weighted centroid leans this far (px) from its area centroid is fitted by its edge [>= 0]
    auto_lean_px: 0.3
    # auto: ... or this fraction of its radius, if larger [>= 0]
    auto_lean_fraction: 0.05
    # edge fits: the edge is where the grey crosses this fraction of the rim's contrast [0.01 to 0.99]
    edge_level: 0.2
    # edge fits: passes of rays, each from the previous pass's ellipse [1 to 5]
    edge_passes: 2
    # auto: Gauss-Newton passes of the shaded-sphere fit after the edge fit (0: edge fit only) [0 to 20]
    shading_fit_iterations: 4
    # the centroid window reaches this far past the blob's radius [>= 1]
    window_margin_px: 1.5
    # > 0: centroid weights clamped at this fraction of the blob's core contrast [0 to 1]
    saturation_fraction: 0
    # passes of the centroid, each re-centring its window [>= 1]
    centroid_iterations: 1
    # a frame with more bright runs than this is given up (a light into the lens) [>= 1]
    max_runs: 200000
    # at most this many detections per image [>= 1]
    max_detections: 512

  # The papers' circular Hough transform.
  hough:
    # step of the votes along a gradient ray [> 0 to 2]
    radius_step_px: 0.5
    # edge points: Sobel gradient magnitude above this [> 0]
    gradient_threshold_grey_per_px: 12
    # a centre needs this fraction of 2 pi min_radius_px votes [> 0]
    min_vote_fraction: 0.5
    # closer peaks are one circle [> 0]
    min_center_distance_px: 3
    # Gaussian smoothing of the accumulator [>= 0]
    accumulator_sigma_px: 1
    # fraction of the circumference with supporting edge points [> 0 to 1]
    min_support_fraction: 0.5
    # edge points this close to the circle support it [> 0]
    support_band_px: 1.5
    # at most this many detections per image [>= 1]
    max_detections: 512

# Per-camera 2-D tracks (track/tracker2d.h) and their association.
tracking_2d:
  # association of detections with tracks: optimal A*, the papers' search, Hungarian (exact | papers | hungarian)
  method: exact
  # C of the reward C / (d + C): a detection this far from its prediction earns 1/2 [> 0]
  reward_c_px: 5
  # d_max: no detection farther than this from a track's prediction joins it [> 0]
  gate_px: 25
  # papers: the search stops after this many goals [>= 1]
  papers_max_goals: 10
  # papers: node budget of the search [>= 1]
  papers_max_nodes: 1000000
  # exact: node budget per connected component, then Hungarian [>= 1]
  exact_max_nodes: 4096
  # a track's gate is at least this many standard deviations of its predicted measurement (chi-square: 4 holds 99.97 %) [>= 0]
  gate_sigmas: 4
  # ... and at least this many times the distance it moves per frame (2: a reversal) [>= 0]
  turn_gate_factor: 2
  # a track missing this many frames in a row keeps its id; one more and it ends [>= 0]
  max_coast_frames: 15
  # merged blobs get a track id but never correct or start a track
  skip_merged_updates: true

  # Constant-acceleration filter of the 2-D tracks, in pixels and seconds.
  motion:
    # square root of the power spectral density of the white jerk noise [> 0]
    process_jerk_std_px_per_s2_5: 5000
    # standard deviation of a measured position per axis [> 0]
    measurement_std_px: 0.5
    # prior standard deviation of a new track's velocity [> 0]
    initial_velocity_std_px_per_s: 1000
    # prior standard deviation of a new track's acceleration [> 0]
    initial_acceleration_std_px_per_s2: 10000
    # a track's second position starts its velocity (two-point differencing)
    two_point_start: true
    # a measurement farther than this many standard deviations from the prediction inflates the covariance to reach it (impacts, stops; 0: off) [>= 0]
    inflation_sigmas: 4

# Which observations of which cameras are one marker (recon/).
correspondence:
  # seeded: the papers' rules without search where there is no choice; papers: as published (seeded | papers)
  method: seeded
  # C of the reward C / (d + C) of a ray d from the intersection [> 0]
  reward_c_mm: 5
  # distance given to a camera that does not see the marker; no farther ray joins [> 0]
  d_max_mm: 20
  # papers: the search stops after this many goals [>= 1]
  papers_max_goals: 1000
  # a marker's rays must pass on average this close to their intersection [> 0]
  goal_distance_threshold_mm: 4
  # a known marker needs more than this many cameras [>= 1]
  n_min_cameras: 1
  # a new marker needs more than this many cameras [>= 1]
  n_min_cameras_new: 2
  # seeded: a known marker over the threshold drops its farthest rays
  drop_estimated_outliers: true
  # seeded: a known marker without a goal takes rays this close to its prediction [>= 0]
  anchor_distance_mm: 30
  # a known marker adopts a camera's unclaimed detection this close to it [>= 0]
  adopt_distance_mm: 4
  # ray pairs closer to parallel than this sine give no intersection [0 to 1]
  min_ray_sin_angle: 0.02
  # the mm thresholds above widen, per ray, to this many detection.noise_sigma_px seen at the point's range (0: fixed) [>= 0]
  gate_sigmas: 3

# Triangulation (DLT + LM) and outlier rejection.
reconstruction:
  # refine the DLT point by Levenberg-Marquardt on the reprojection error
  refine_lm: true
  # an observation farther than this from its reprojection is dropped ... [> 0]
  max_reprojection_error_px: 2
  # ... or than this many detection.noise_sigma_px, when larger [>= 0]
  reprojection_sigmas: 4
  # fewest cameras a marker is triangulated from [>= 2]
  min_cameras: 2
  # LM iterations at most [>= 1]
  lm_max_iterations: 30
  # LM initial damping relative to the mean diagonal of J^T J [> 0]
  lm_initial_lambda: 1e-04
  # LM stops when the step is below this, relative to |X| + 1 [> 0]
  lm_step_tolerance: 1e-08
  # LM stops when the cost falls by less than this fraction [> 0]
  lm_cost_tolerance: 1e-14

# 3-D marker tracks: ids, coasting, re-acquisition.
tracking_3d:
  # a track not reconstructed keeps its id this long, then ends [>= 0]
  max_coast_s: 1
  # a new track is output from its n-th consecutive frame set on [>= 1]
  confirm_frames: 1
  # output coasting tracks at their prediction (not written to tracks.csv)
  output_coasting: false
  # a new marker this close to an unseen track's prediction takes its id ... [>= 0]
  reacquire_distance_mm: 20
  # ... or this many standard deviations of the prediction and the new point ... [>= 0]
  reacquire_sigmas: 4
  # ... or this many times the distance the track moves at its speed since it was seen [>= 0]
  turn_gate_factor: 2
  # ... whichever is largest, at most this far [>= 0]
  max_reacquire_distance_mm: 1000
  # a 2-D track's marker id not confirmed for this many frame sets is forgotten [>= 1]
  id_map_ttl_frames: 60

  # Constant-acceleration filter of the 3-D tracks, in millimetres and seconds.
  motion:
    # square root of the power spectral density of the white jerk noise [> 0]
    process_jerk_std_mm_per_s2_5: 20000
    # standard deviation of a measured position per axis [> 0]
    measurement_std_mm: 0.5
    # prior standard deviation of a new track's velocity [> 0]
    initial_velocity_std_mm_per_s: 2000
    # prior standard deviation of a new track's acceleration [> 0]
    initial_acceleration_std_mm_per_s2: 20000
    # a track's second position starts its velocity (two-point differencing)
    two_point_start: true
    # a measurement farther than this many standard deviations from the prediction inflates the covariance to reach it (impacts, stops; 0: off) [>= 0]
    inflation_sigmas: 4

# Rigid bodies (bodies/, docs/bodies.md): identification, pose, prediction. The designs come from `ocelli track --bodies FILE` or the main's `bodies:` key.
bodies:
  # a distance agrees with the design within this many standard deviations of the points' noise (plus twice the design's tolerance_mm) [> 0]
  gate_sigmas: 4
  # standard deviation of a point without a covariance [> 0]
  default_point_sd_mm: 0.3
  # fewest design markers a body is found with [>= 3]
  min_markers: 3
  # search without prior: seed pairs tried per body at most [>= 1]
  max_seeds: 4096
  # refine the Kabsch pose on the 2-D observations (reprojection error)
  refine_2d: true
  # Gauss-Newton steps from the Kabsch pose [>= 0]
  max_refine_iterations: 1
  # an observation farther than this from its marker's projection is not used [> 0]
  max_observation_error_px: 3
  # a body not found is predicted (constant velocity and turn rate) this long [>= 0]
  max_predict_s: 0.25
  # a body lost (or not yet seen) is searched for at most this often (0: every frame set) [>= 0]
  search_interval_s: 0.1
  # a body's markers take the body's ids (1000000 + 1000 body + marker)
  rename_markers: true
