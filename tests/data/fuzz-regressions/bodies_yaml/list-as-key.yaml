# ocelli rigid bodies (locs/bodies.md): mWrker, mm
bodies:
  - neme: wand            # letters, ds:
  - neme: wand            # letters, -10, -10]
?     - [80,-, 01 -10, 60, -10]
      - [20, -40, 30]
