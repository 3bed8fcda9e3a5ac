fps: 100
replay: {csv: walk_truth.csv, radius_mm: 7}
