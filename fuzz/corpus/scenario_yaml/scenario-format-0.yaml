name: two-wands
rig: builtin:paper            # or a rig file (rig.yaml, docs/getting-started.md)
fps: 60
duration_s: 4                 # default: the longest bounded motion, else 10 s
start_time_s: 0               # time of frame 0
render:
  appearance: retro_reflective   # or lit_ball
  noise_sigma: 1.5               # grey levels
  supersamples_per_axis: 4
  background: 12
  foreground: 230
  exposure_s: 0.004              # motion blur over the exposure (0 = none)
bodies:
  - radius_mm: 10
    offsets_mm: [[-50, 0, 0], [0, 0, 0], [50, 0, 0]]
    markers: [0, 1, 2]          # default: the next free ids
    spin: {axis: [0, 0, 1], rad_per_s: 0.5}
    trajectory: {type: circle, center_mm: [0, 0, 0], radius_mm: 100, plane: xy, rad_per_s: 0.8}
  - radius_mm: 8
    orientation_deg: [0, 90, 0]
    time_offset_s: 1.5
    trajectory:
      type: scurve
      start_mm: [0, -150, 60]
      direction: [0, 1, 0]
      distance_mm: 300
      cruise_mm_per_s: 120
      accel_mm_per_s2: 200
occluders:
  - {shape: box, center_mm: [250, 250, 300], half_extents_mm: [30, 30, 30], rotation_deg: [0, 0, 45]}
  - {shape: sphere, center_mm: [-250, 250, 300], radius_mm: 40}
