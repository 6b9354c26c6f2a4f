# @package _global_
# Section VII: static target (Figs. 12-15), target on a line (Figs. 18-20), random-walk target
# (Fig. 21), pushes while tracking a moving target (Figs. 22-23), all with the Gompertz shaping of
# eq. 21 on, as deployed in the paper.
#   python -m buv.eval eval=section7 checkpoint=runs/<date>/<time>
scenarios: [static, line, random_walk, push_line]
gompertz: true
