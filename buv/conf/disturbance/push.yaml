# @package env.disturbance
# Section VII-C: random force/moment impulses on the body (the paper's wooden sticks).
state: {enabled: false}
control: {enabled: false}
push: {enabled: true}
