# Eqs. 17-18 with the paper's schedule as eq. 18 reads: PRO_t = PRO_0 0.999^t with t the training
# steps (the control steps of the loop: every vehicle acts once per step, num_envs frames), and
# the 0.01 floor on the draw. PRO_t < 0.01 after 4,603 steps (73,648 frames of 16 vehicles): the
# PID takes 1.7% of the actions at 65k frames, against ~14% under pid.yaml's per-frame default.
enabled: true
decay: 0.999
floor: 0.01
unit: steps
