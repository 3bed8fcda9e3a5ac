%YAML:1.0
---
         dt pe:nwxx $8
        54e-01
