gaze:
  lambda_per_s: -1
