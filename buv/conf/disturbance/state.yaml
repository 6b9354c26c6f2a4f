# @package env.disturbance
# Section VI: Gaussian noise on the observed target position, at random moments (paper: 50 mm).
state: {enabled: true, std_mm: 50.0}
control: {enabled: false}
push: {enabled: false}
