# @package _global_
# Table III / Figs. 8-9: the trained actor against the PID under state disturbance (50 mm std on
# the observed target position) and control disturbance (std 0.5 on the executed frequencies),
# from (800, +-200) mm. Needs checkpoint=<run dir>.
#   python -m buv.eval eval=table3 checkpoint=runs/<date>/<time>
controller: both
scenarios: [state_disturbance, control_disturbance]
episodes: 8
