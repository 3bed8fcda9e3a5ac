# ocelli rigid bodies (docs/bodies.md): marker centres in the body frame, mm
bodies:
  - name: wand            # letters, digits, - _ .
    tolerance_mm: 0.5     # optional (0.5)
    markers_mm:           # at least 3; the marker order is the design's order
      - [-80, -10, -10]
      - [80, -10, -10]
      - [-30, 60, -10]
      - [20, -40, 30]
