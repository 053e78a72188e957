image: small_slam.pgm
mode: trinary
resolution: 0.05
origin: [-3.2, -2.1, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

