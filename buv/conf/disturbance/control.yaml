# @package env.disturbance
# Section VI: Gaussian noise on the executed fin frequencies, at random moments (paper: "0.5").
state: {enabled: false}
control: {enabled: true, std: 0.5}
push: {enabled: false}
