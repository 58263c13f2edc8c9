walk:
  mode: continuous
  max_step_m: 0.08
safety:
  max_step_m: 0.3
