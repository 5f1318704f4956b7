%YAML:1.0
---
# OpenCV FileStorage, as written by cv2.FileStorage after cv2.calibrateCamera (example values
# for a 320x240 tip camera with a 68 degree horizontal field of view; calibrate yours).
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 237.21, 0., 160., 0., 237.21, 120., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.05, 0., 0., 0., 0. ]
