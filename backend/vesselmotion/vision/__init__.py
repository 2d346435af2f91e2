"""Pure numpy + OpenCV: camera model and calibration, detectors, pose solvers, sub-pixel work."""
